"""Repair: consecutive vertices closer than `panel_geometry.DUPLICATE_CM` become one.

The zero-length edge between them has no direction (a curve on it means nothing), so it is
removed: the first vertex stays, the next edge starts there and keeps its curve over the moved
start. A stitch on the removed edge is dropped; stitch indices past it shift down. Panels that
would keep fewer than 3 vertices are left to `drop_invalid_panels`."""
from __future__ import annotations

import numpy as np

from ..diagnostics import Diagnostic, make
from ..ir import Garment, Panel
from . import Pass
from ._shared import collapse_until_clean, panel_name
from .panel_geometry import DUPLICATE_CM


def _choose(g: Garment, i: int, p: Panel):
    n = len(p.vertices)
    gaps = np.hypot(*(np.roll(p.vertices, -1, axis=0) - p.vertices).T)
    close = np.nonzero(gaps < DUPLICATE_CM)[0]
    if not len(close):
        return None
    e = int(close[0])
    return e, True, lambda lost: make(
        "GSL605", f"{panel_name(g, i)}: vertices {e} and {(e + 1) % n} are {gaps[e] * 10:.3f} mm apart",
        ("panels", i, "vertices", (e + 1) % n),
        fix=f"vertex {(e + 1) % n} merged into vertex {e}, edge {e} removed, later edges renumbered{lost}")


def run(g: Garment) -> tuple[Garment, list[Diagnostic]]:
    return collapse_until_clean(g, _choose)


PASS = Pass("snap_vertices", "repair", run,
            "consecutive vertices closer than 0.005 cm are merged; the zero-length edge and any stitch on it go")
