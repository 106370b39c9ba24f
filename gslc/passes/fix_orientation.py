"""Repair: an edge loop that faces into the garment is reversed, where that is unambiguous.

Unambiguous: the loop normal points inward at a cosine of at most -`UNAMBIGUOUS_COS` (every
panel of the shared data is at +0.24 or more), and reversing does not make more of the panel's
stitches pair their ends the wrong way round in 3D (`stitch_geometry.FLIP_RATIO`). Reversal
keeps the shape: vertex 0 stays first and the others run backwards, edge j becomes the old edge
n-1-j traversed the other way (Bézier controls mirrored, an arc's side flipped), and stitch edge
indices follow; right_wrong flags are kept."""
from __future__ import annotations

from dataclasses import replace

from ..diagnostics import Diagnostic, make
from ..geometry import reversed_edge
from ..ir import EdgeRef, Garment, Panel, Stitch
from . import Pass
from ._shared import panel_name, stitch_refs_ok
from .loop_orientation import UNAMBIGUOUS_COS, facing
from .stitch_geometry import FLIP_RATIO, checkable, pairing_ratio


def reverse_loop(p: Panel) -> Panel:
    n = len(p.vertices)
    order = [0] + list(range(n - 1, 0, -1))
    edges = tuple(reversed_edge(p.edges[n - 1 - j]) for j in range(n))
    return replace(p, vertices=p.vertices[order], edges=edges)


def _reindexed(stitches, name: str, n: int) -> tuple[Stitch, ...]:
    def ref(r: EdgeRef) -> EdgeRef:
        return EdgeRef(name, n - 1 - r.edge) if r.panel == name and 0 <= r.edge < n else r

    return tuple(Stitch(ref(s.a), ref(s.b), s.right_wrong) for s in stitches)


def _flipped(g: Garment, name: str) -> int:
    return sum(1 for s in g.stitches if name in (s.a.panel, s.b.panel) and checkable(g, s)
               and pairing_ratio(g, s) > FLIP_RATIO)


def run(g: Garment) -> tuple[Garment, list[Diagnostic]]:
    diags = []
    for i, cos in facing(g).items():
        if cos > -UNAMBIGUOUS_COS:
            continue
        p = g.panels[i]
        n = len(p.vertices)
        trial = replace(g, panels=g.panels[:i] + (reverse_loop(p),) + g.panels[i + 1:],
                        stitches=_reindexed(g.stitches, p.name, n))
        before, after = _flipped(g, p.name), _flipped(trial, p.name)
        if after > before:
            continue
        moved = sum(1 for s in g.stitches if p.name in (s.a.panel, s.b.panel) and stitch_refs_ok(g, s))
        diags.append(make("GSL604", f"{panel_name(g, i)} faced into the garment (cosine {cos:.2f})",
                          ("panels", i, "vertices"),
                          fix=f"loop reversed: vertices 1..{n - 1} and edges in reverse order, curves reversed"
                              + (f", edge indices of {moved} stitch{'es' if moved != 1 else ''} remapped" if moved else "")
                              + (f"; flipped-looking stitches {before} → {after}" if before != after else "")))
        g = trial
    return g, diags


PASS = Pass("fix_orientation", "repair", run,
            "inward-facing edge loops are reversed where unambiguous (vertices, curves, stitch indices)")
