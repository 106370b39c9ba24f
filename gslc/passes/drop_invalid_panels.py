"""Repair: a panel that still has an error from `panel_geometry` or `curve_params` (after the
repairs before this one) cannot be meshed and is removed, with every stitch that names it."""
from __future__ import annotations

from dataclasses import replace

from ..diagnostics import CODES, Diagnostic, Severity, make
from ..ir import Garment
from . import Pass
from ._shared import panel_name
from .curve_params import check_edges
from .panel_geometry import check_panel


def run(g: Garment) -> tuple[Garment, list[Diagnostic]]:
    bad = {}
    for i in range(len(g.panels)):
        errors = [d for d in check_panel(g, i) + check_edges(g, i) if d.severity is Severity.ERROR]
        if errors:
            bad[i] = errors
    if not bad:
        return g, []
    names = {g.panels[i].name for i in bad}
    diags = []
    for i, errors in bad.items():
        lost = [k + 1 for k, s in enumerate(g.stitches) if s.a.panel == g.panels[i].name or s.b.panel == g.panels[i].name]
        why = "; ".join(sorted({f"{d.code} {CODES[d.code].title}" for d in errors}))
        diags.append(make("GSL602", f"{panel_name(g, i)} dropped: {why}", ("panels", i),
                          fix="panel removed" + (f" with stitch{'es' if len(lost) > 1 else ''} "
                                                 f"{', '.join(map(str, lost))}" if lost else "")))
    panels = tuple(p for i, p in enumerate(g.panels) if i not in bad)
    stitches = tuple(s for s in g.stitches if s.a.panel not in names and s.b.panel not in names)
    return replace(g, panels=panels, stitches=stitches), diags


PASS = Pass("drop_invalid_panels", "repair", run,
            "panels with a remaining geometry or curve error are removed, with their stitches")
