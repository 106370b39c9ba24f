"""Repair: consecutive vertices closer than `panel_geometry.DUPLICATE_CM` become one.

The zero-length edge between them has no direction (a curve on it means nothing), so it is
removed: the first vertex stays, the next edge starts there and keeps its curve over the moved
start. A stitch on the removed edge is dropped; stitch indices past it shift down. Panels that
would keep fewer than 3 vertices are left to `drop_invalid_panels`."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..diagnostics import Diagnostic, make
from ..ir import Garment
from . import Pass
from ._shared import collapse_edge, is_finite, panel_name, reindex_stitches
from .panel_geometry import DUPLICATE_CM


def run(g: Garment) -> tuple[Garment, list[Diagnostic]]:
    diags = []
    for i in range(len(g.panels)):
        while True:
            p = g.panels[i]
            n = len(p.vertices)
            if n <= 3 or len(p.edges) != n or not is_finite(p):
                break
            gaps = np.hypot(*(np.roll(p.vertices, -1, axis=0) - p.vertices).T)
            close = np.nonzero(gaps < DUPLICATE_CM)[0]
            if not len(close):
                break
            e = int(close[0])
            new, index = collapse_edge(p, e, keep_start=True)
            stitches, dropped = reindex_stitches(g.stitches, p.name, index)
            lost = f"; stitch {', '.join(str(k + 1) for k in dropped)} on it dropped" if dropped else ""
            diags.append(make("GSL605", f"{panel_name(g, i)}: vertices {e} and {(e + 1) % n} are "
                                        f"{gaps[e] * 10:.3f} mm apart", ("panels", i, "vertices", (e + 1) % n),
                              fix=f"vertex {(e + 1) % n} merged into vertex {e}, edge {e} removed, "
                                  f"later edges renumbered{lost}"))
            g = replace(g, panels=g.panels[:i] + (new,) + g.panels[i + 1:], stitches=tuple(stitches))
    return g, diags


PASS = Pass("snap_vertices", "repair", run,
            "consecutive vertices closer than 0.005 cm are merged; the zero-length edge and any stitch on it go")
