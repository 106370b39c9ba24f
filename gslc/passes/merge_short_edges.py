"""Repair: an edge shorter than `panel_geometry.SHORT_EDGE_CM` is merged into a neighbour.

The neighbour that continues the short edge most nearly in a straight line (the collinear one,
when there is one) absorbs it: their shared vertex goes and the neighbour stretches to the
short edge's far end (by less than 0.01 cm), keeping its curve. A stitch on the merged edge is
dropped; stitch indices past it shift down. Panels that would keep fewer than 3 vertices are
left to `drop_invalid_panels`."""
from __future__ import annotations

import numpy as np

from .. import geometry
from ..diagnostics import Diagnostic, make
from ..ir import Garment, Panel
from . import Pass
from ._shared import collapse_until_clean, edge_length, edge_name
from .panel_geometry import SHORT_EDGE_CM


def _direction(p: Panel, e: int, at_end: bool) -> np.ndarray:
    """Unit tangent of edge e at its end (at_end) or start, in the direction of travel."""
    pts = geometry.dense(p.edges[e], *p.edge_endpoints(e), 64)
    d = pts[-1] - pts[-2] if at_end else pts[1] - pts[0]
    norm = float(np.hypot(*d))
    return d / norm if norm > 0 else d


def _turn(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arccos(np.clip(a @ b, -1.0, 1.0)))


def _choose(g: Garment, i: int, p: Panel):
    n = len(p.vertices)
    lengths = [edge_length(p, e) for e in range(n)]
    short = [e for e in range(n) if lengths[e] < SHORT_EDGE_CM]
    if not short:
        return None
    e = short[0]
    prev_i, next_i = (e - 1) % n, (e + 1) % n
    d = p.vertices[(e + 1) % n] - p.vertices[e]
    d = d / max(float(np.hypot(*d)), 1e-300)
    # keep_start: the next edge stretches back to the short edge's start, and vice versa
    turn_next = _turn(d, _direction(p, next_i, at_end=False))
    turn_prev = _turn(_direction(p, prev_i, at_end=True), d)
    keep_start = turn_next < turn_prev
    into, angle = (next_i, turn_next) if keep_start else (prev_i, turn_prev)
    return e, keep_start, lambda lost: make(
        "GSL601", f"{edge_name(g, i, e)} is {lengths[e] * 10:.3f} mm long", ("panels", i, "edges", e),
        fix=f"merged into edge {into} (turning {np.degrees(angle):.1f}° from it), later edges renumbered{lost}")


def run(g: Garment) -> tuple[Garment, list[Diagnostic]]:
    return collapse_until_clean(g, _choose)


PASS = Pass("merge_short_edges", "repair", run,
            "edges shorter than 0.01 cm are merged into the neighbour that continues them most nearly straight")
