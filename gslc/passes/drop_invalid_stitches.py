"""Repair: stitches that `stitch_refs` rejects are removed.

A stitch naming a missing panel or edge, joining an edge to itself, or repeating another is
dropped. Where several stitches share an edge, the one whose two edge lengths agree best stays
(ties: the earlier one), so that a duplicated or dangling end loses to the real seam."""
from __future__ import annotations

from dataclasses import replace

from ..diagnostics import CODES, Diagnostic, make
from ..ir import Garment
from . import Pass
from ._shared import is_well_formed, ref_name
from .stitch_geometry import length_ratio
from .stitch_refs import check_stitches


def run(g: Garment) -> tuple[Garment, list[Diagnostic]]:
    problems = check_stitches(g)
    if not problems:
        return g, []
    broken = {k: d for k, is_broken, d in problems if is_broken}
    # stitches competing for an edge: keep the best-matched ones, greedily
    contenders = [k for k in range(len(g.stitches)) if k not in broken]

    def fit(k):
        s = g.stitches[k]
        ok = all(is_well_formed(g.panel(r.panel)) for r in (s.a, s.b))
        return (length_ratio(g, s) if ok else float("inf"), k)

    used, keep, lost = set(), set(), {}
    for k in sorted(contenders, key=fit):
        s = g.stitches[k]
        clash = next((r for r in (s.a, s.b) if r in used), None)
        if clash is None:
            used.update((s.a, s.b))
            keep.add(k)
        else:
            lost[k] = clash
    diags = []
    for k in sorted(set(broken) | set(lost)):
        s = g.stitches[k]
        what = f"stitch {k + 1} ({ref_name(s.a)} with {ref_name(s.b)})"
        if k in broken:
            reason = CODES[broken[k].code].title
        else:
            owner = next(j for j in keep if lost[k] in (g.stitches[j].a, g.stitches[j].b))
            reason = f"{ref_name(lost[k])} is better matched by stitch {owner + 1}"
        diags.append(make("GSL603", f"{what} dropped: {reason}", ("stitches", k), fix="stitch removed"))
    stitches = tuple(s for k, s in enumerate(g.stitches) if k in keep)
    return replace(g, stitches=stitches), diags


PASS = Pass("drop_invalid_stitches", "repair", run,
            "stitches with a bad, self or duplicate reference are removed; an edge in several stitches "
            "keeps the best length-matched one")
