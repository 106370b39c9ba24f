"""The conformance suite runner: `DIR/valid/*.gsl.json` must lint with no error or warning;
each `DIR/invalid/NAME.gsl.json` must report exactly the error- and warning-level codes listed
in `DIR/invalid/NAME.expected.json` ({"codes": [...], "description": "..."}).
Another implementation can run the same corpus by reproducing this rule."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from .diagnostics import Severity
from .lint import lint_file


@dataclass
class CaseResult:
    path: Path
    ok: bool
    expected: list[str]
    got: list[str]
    description: str = ""


def reported_codes(path: Path) -> list[str]:
    res = lint_file(path)
    return sorted({d.code for d in res.diagnostics if d.severity in (Severity.ERROR, Severity.WARNING)})


def cases(root: Path) -> list[tuple[Path, list[str], str]]:
    out = [(p, [], "valid document") for p in sorted((root / "valid").glob("*.gsl.json"))]
    for p in sorted((root / "invalid").glob("*.gsl.json")):
        side = p.with_name(p.name.removesuffix(".gsl.json") + ".expected.json")
        spec = json.loads(side.read_text()) if side.exists() else {"codes": None}
        out.append((p, spec.get("codes"), spec.get("description", "")))
    return out


def run(root: str | Path) -> list[CaseResult]:
    results = []
    for path, expected, what in cases(Path(root)):
        got = reported_codes(path)
        ok = expected is not None and got == sorted(expected)
        results.append(CaseResult(path, ok, expected or [], got, what))
    return results
