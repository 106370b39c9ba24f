"""Analysis: the garment has panels, each panel is stitched, and the stitches hold the panels
together as one piece (true of every garment in the shared data)."""
from __future__ import annotations

from ..diagnostics import Diagnostic, make
from ..ir import Garment
from . import Pass
from ._shared import panel_name, stitch_refs_ok


def components(g: Garment) -> list[list[int]]:
    """Panel positions grouped by the stitches that connect them (valid stitches only)."""
    index = g.panel_index()
    root = list(range(len(g.panels)))

    def find(i):
        while root[i] != i:
            root[i] = root[root[i]]
            i = root[i]
        return i

    for s in g.stitches:
        if stitch_refs_ok(g, s, index):
            a, b = find(index[s.a.panel]), find(index[s.b.panel])
            root[max(a, b)] = min(a, b)
    groups: dict[int, list[int]] = {}
    for i in range(len(g.panels)):
        groups.setdefault(find(i), []).append(i)
    return list(groups.values())


def run(g: Garment) -> tuple[Garment, list[Diagnostic]]:
    if not g.panels:
        return g, [make("GSL507", "the garment has no panels", ("panels",))]
    if len(g.panels) == 1:
        return g, []
    index = g.panel_index()
    stitched = {r.panel for s in g.stitches if stitch_refs_ok(g, s, index) for r in (s.a, s.b)}
    diags = [make("GSL502", f"{panel_name(g, i)} has no stitches", ("panels", i))
             for i, p in enumerate(g.panels) if p.name not in stitched]
    parts = [c for c in components(g) if any(g.panels[i].name in stitched for i in c)]
    if len(parts) > 1:
        sizes = ", ".join(f"{{{', '.join(g.panels[i].name for i in c)}}}" for c in parts)
        diags.append(make("GSL506", f"the stitches hold the panels together in {len(parts)} unconnected parts: {sizes}",
                          ("stitches",)))
    return g, diags


PASS = Pass("connectivity", "analysis", run,
            "the garment has panels, every panel is stitched, and the stitched panels form one piece")
