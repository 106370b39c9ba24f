"""The pass manager: one ordered registry of IR passes, each a pure function
`Garment -> (Garment, list[Diagnostic])` in a module of its own.

Analysis passes return the garment unchanged and only diagnose; repair passes return a new
garment and say what they changed (diagnostics with a `fix`)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ..diagnostics import Diagnostic
from ..ir import Garment

PassFn = Callable[[Garment], "tuple[Garment, list[Diagnostic]]"]


@dataclass(frozen=True)
class Pass:
    name: str
    kind: str  # "analysis" or "repair"
    run: PassFn
    summary: str


# The ordered registry (filled by the pass modules listed in _MODULES).
REGISTRY: list[Pass] = []
_MODULES: list[str] = []


def _load():
    if not REGISTRY:
        import importlib

        for m in _MODULES:
            REGISTRY.append(importlib.import_module(f"{__name__}.{m}").PASS)
    return REGISTRY


def select(names: list[str] | None = None, kind: str | None = None) -> list[Pass]:
    passes = _load()
    if names is not None:
        known = {p.name for p in passes}
        unknown = [n for n in names if n not in known]
        if unknown:
            raise KeyError(", ".join(unknown))
        passes = [p for p in passes if p.name in names]
    return [p for p in passes if kind is None or p.kind == kind]


def run_passes(g: Garment, passes: list[Pass]) -> tuple[Garment, list[Diagnostic]]:
    diags: list[Diagnostic] = []
    for p in passes:
        g, d = p.run(g)
        diags.extend(d)
    return g, diags


def run_analysis(g: Garment, names: list[str] | None = None) -> list[Diagnostic]:
    return run_passes(g, select(names, "analysis"))[1]
