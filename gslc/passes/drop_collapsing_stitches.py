"""Repair: while the stitches would join both ends of an edge into one point (GSL802: lowering
refuses such a garment), the worst length-matched of the stitches involved is removed.

Runs after fix_orientation: a panel whose loop runs backwards makes correct stitches look
crossed until it is turned."""
from __future__ import annotations

from dataclasses import replace

from ..diagnostics import CODES, Diagnostic, make
from ..ir import Garment
from . import Pass
from ._shared import ref_name
from .stitch_geometry import collapsed_edges, length_ratio


def run(g: Garment) -> tuple[Garment, list[Diagnostic]]:
    diags = []
    while collapsed := collapsed_edges(g):
        k = max({k for k, _ in collapsed}, key=lambda k: (length_ratio(g, g.stitches[k]), k))
        s = g.stitches[k]
        diags.append(make("GSL603", f"stitch {k + 1} ({ref_name(s.a)} with {ref_name(s.b)}) dropped: "
                                    f"{CODES['GSL802'].title}", ("stitches", k), fix="stitch removed"))
        g = replace(g, stitches=g.stitches[:k] + g.stitches[k + 1:])
    return g, diags


PASS = Pass("drop_collapsing_stitches", "repair", run,
            "of stitches that would join both ends of an edge, the worst length-matched are removed")
