"""Edge discretization: each panel's outline as a closed polyline at a target resolution.

Every edge is cut into segments of equal arc length (`geometry.by_arc_length`), at least one,
each at most `resolution` cm long. The two edges of a stitch get the same count (the larger
one), so their vertices correspond one to one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import geometry
from ..ir import EdgeRef, Garment, Panel


@dataclass(frozen=True, eq=False)
class PanelBoundary:
    """A panel's outline as a loop of points: edge i owns loop points
    start[i] .. start[i] + segments[i] (the last one, mod the loop length, is edge i+1's start)."""

    points: np.ndarray  # (n, 2) panel-local cm; the first point is not repeated at the end
    start: np.ndarray  # (E,) int64: loop index of each edge's first point
    segments: np.ndarray  # (E,) int64: segment count of each edge

    def edge_vertices(self, edge: int) -> np.ndarray:
        """Loop indices of the edge's points, from its start to its end (segments + 1 of them)."""
        s, k = int(self.start[edge]), int(self.segments[edge])
        return (s + np.arange(k + 1)) % len(self.points)


def segment_counts(garment: Garment, resolution: float) -> dict[EdgeRef, int]:
    """Segments per edge: ceil(length / resolution), at least 1, raised to the partner edge's
    count on stitched edges."""
    counts: dict[EdgeRef, int] = {}
    for p in garment.panels:
        for i, e in enumerate(p.edges):
            n = math.ceil(geometry.length(e, *p.edge_endpoints(i)) / resolution - 1e-9)
            counts[EdgeRef(p.name, i)] = max(1, n)
    stitched = [s for s in garment.stitches if s.a in counts and s.b in counts]
    changed = True
    while changed:  # one pass unless an edge is in several stitches (lint's GSL213)
        changed = False
        for s in stitched:
            n = max(counts[s.a], counts[s.b])
            if counts[s.a] != n or counts[s.b] != n:
                counts[s.a] = counts[s.b] = n
                changed = True
    return counts


def discretize_panel(panel: Panel, segments: list[int]) -> PanelBoundary:
    parts = []
    for i, e in enumerate(panel.edges):
        p0, p1 = panel.edge_endpoints(i)
        parts.append(geometry.by_arc_length(e, p0, p1, segments[i])[:-1])
    seg = np.asarray(segments, dtype=np.int64)
    start = np.concatenate([[0], np.cumsum(seg)[:-1]]).astype(np.int64)
    return PanelBoundary(np.concatenate(parts), start, seg)


def discretize(garment: Garment, resolution: float) -> list[PanelBoundary]:
    """One PanelBoundary per panel, in garment order."""
    counts = segment_counts(garment, resolution)
    return [discretize_panel(p, [counts[EdgeRef(p.name, i)] for i in range(len(p.edges))])
            for p in garment.panels]
