"""Panel triangulation: a constrained quality Delaunay mesh of one boundary loop (`triangle`).

Switches: p (triangulate the segment loop), Y (no Steiner points on the boundary, so the
boundary vertices stay exactly the discretized ones and seams keep their 1:1 correspondence),
q20 (minimum angle 20°), a (maximum triangle area), Q (quiet). The input loop comes back as
vertices 0..n-1 in its own order; interior vertices follow.
"""
from __future__ import annotations

import numpy as np
import shapely
import triangle

MIN_ANGLE = 20.0  # degrees (triangle's q switch)
# Maximum triangle area = MAX_AREA_FACTOR · resolution². At 0.6 the mean edge length of the
# interior mesh comes out at the resolution (measured: 0.98 cm at 1 cm on a 50 cm square);
# √3/4 ≈ 0.43 (equilateral triangles of side `resolution`) gives 0.83 cm and 40% more vertices.
MAX_AREA_FACTOR = 0.6


class TriangulationError(ValueError):
    pass


def loop_problem(points: np.ndarray) -> str | None:
    """Why a closed loop cannot be meshed, or None when it can. A loop that crosses itself
    can: triangle inserts a vertex at each crossing and meshes every region the loop encloses
    (lint reports the crossing as GSL403)."""
    if len(points) < 3:
        return "fewer than 3 boundary points"
    if (np.abs(points - np.roll(points, -1, axis=0)).max(axis=1) == 0).any():
        return "two consecutive boundary points coincide"
    poly = shapely.Polygon(points)
    if not poly.is_valid:
        reason = shapely.is_valid_reason(poly)
        if not reason.startswith(("Self-intersection", "Ring Self-intersection")):
            return reason
        # crossings are fine, but a boundary that runs back over itself (overlapping segments)
        # crashes triangle: noding the ring then merges the overlap and loses length
        ring = shapely.LineString(np.vstack([points, points[:1]]))
        if shapely.unary_union(ring).length < ring.length * (1 - 1e-9) - 1e-9:
            return "the boundary runs back over itself (overlapping segments)"
    if shapely.make_valid(poly).area <= 0.0:
        return "zero area"
    return None


def triangulate_loop(points: np.ndarray, resolution: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices (m, 2), faces (f, 3), on_boundary (m,) bool) of the region bounded by the loop
    `points`; vertices[:n] == points, any crossing vertices of a self-intersecting loop are
    further boundary vertices. Faces are counter-clockwise in the 2D frame.
    Raises TriangulationError."""
    problem = loop_problem(points)
    if problem is not None:
        raise TriangulationError(problem)
    n = len(points)
    ring = np.arange(n)
    segments = np.stack([ring, np.roll(ring, -1)], axis=1)
    max_area = MAX_AREA_FACTOR * resolution * resolution
    out = triangle.triangulate({"vertices": points, "segments": segments},
                               f"pYQq{MIN_ANGLE:g}a{max_area:.6g}")
    verts, faces = out.get("vertices"), out.get("triangles")
    if faces is None or len(faces) == 0 or len(verts) < n or not np.array_equal(verts[:n], points):
        raise TriangulationError("triangle did not keep the boundary loop")
    faces = faces.astype(np.int64)
    corners = verts[faces]
    d1, d2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    cw = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] < 0
    faces[cw] = faces[cw][:, ::-1]
    on_boundary = out["vertex_markers"].ravel() != 0
    return verts, faces, on_boundary
