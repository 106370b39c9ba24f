"""Analysis: every panel is a simple polygon with area, checked with shapely on the dense
outline (`geometry.panel_outline`, curves included)."""
from __future__ import annotations

import numpy as np
import shapely

from .. import geometry
from ..diagnostics import Diagnostic, make
from ..ir import Garment
from . import Pass
from ._shared import edge_length, edge_name, is_finite, panel_name

DUPLICATE_CM = 0.005  # consecutive vertices closer than this coincide (≈ one text quantum at σ = 2.5)
SHORT_EDGE_CM = 0.01  # shorter edges make sliver triangles (the shared data's shortest is 0.016)
MIN_AREA_CM2 = 1.0  # the shared data's smallest panel has 17.6 cm²
MAX_COORD_CM = 2000.0  # the shared data reaches 893 cm (a wide circle skirt)
LOBE_FRACTION = 0.05  # wrongly enclosed area of a crossing outline that still meshes as one sheet


def _winding(poly: np.ndarray, q) -> int:
    d = poly - np.asarray(q, float)
    a = np.arctan2(d[:, 1], d[:, 0])
    turn = np.diff(np.append(a, a[0]))
    turn = (turn + np.pi) % (2 * np.pi) - np.pi
    return int(round(turn.sum() / (2 * np.pi)))


def _crossings(g: Garment, i: int) -> list[tuple[int, int, np.ndarray, float]]:
    """(edge, edge, point, overlap length) for each pair of edges that meet anywhere but at a
    shared end; the overlap is the length (cm) along which they run over each other."""
    p = g.panels[i]
    n = len(p.edges)
    lines = [shapely.LineString(geometry.dense(e, *p.edge_endpoints(k), 64)) for k, e in enumerate(p.edges)]
    out = []
    for a in range(n):
        for b in range(a + 1, n):
            x = shapely.intersection(lines[a], lines[b])
            if x.is_empty:
                continue
            pts = shapely.get_coordinates(x)
            shared = ([p.vertices[b]] if b == a + 1 else []) + ([p.vertices[0]] if (a, b) == (0, n - 1) else [])
            for s in shared:
                pts = pts[np.hypot(*(pts - s).T) > 10 * DUPLICATE_CM]
            if len(pts):
                out.append((a, b, pts[0], float(shapely.length(x))))
    return out


def check_panel(g: Garment, i: int) -> list[Diagnostic]:
    p = g.panels[i]
    who, path = panel_name(g, i), ("panels", i)
    n = len(p.vertices)
    if len(p.edges) != n:
        return [make("GSL203", f"{who} has {n} vertices but {len(p.edges)} edges", path + ("edges",))]
    if not is_finite(p):
        return [make("GSL410", f"{who} has a NaN, infinite or astronomically large (>= 1e12) vertex, placement or "
                               "curve parameter", path)]
    out = []
    far = float(max(np.abs(p.vertices).max(initial=0.0), np.abs(p.placement.translation).max()))
    if far > MAX_COORD_CM:
        key = "vertices" if np.abs(p.vertices).max(initial=0.0) > MAX_COORD_CM else "translation"
        out.append(make("GSL409", f"{who}: a coordinate reaches {far:g} cm (limit {MAX_COORD_CM:g} cm)",
                        path + (key,), help="the repair `clamp_outliers` clamps it"))
    if n < 3:
        return out + [make("GSL401", f"{who} has {n} vertices; a panel needs at least 3", path + ("vertices",))]
    gaps = np.hypot(*(np.roll(p.vertices, -1, axis=0) - p.vertices).T)
    for k in np.nonzero(gaps < DUPLICATE_CM)[0]:
        out.append(make("GSL402", f"{who}: vertices {k} and {(k + 1) % n} coincide "
                                  f"({gaps[k] * 10:.3f} mm apart)", path + ("vertices", int((k + 1) % n)),
                        help="the repair `snap_vertices` merges them"))
    for k in range(n):
        if gaps[k] >= DUPLICATE_CM and (length := edge_length(p, k)) < SHORT_EDGE_CM:
            out.append(make("GSL408", f"{edge_name(g, i, k)} is {length * 10:.3f} mm long "
                                      f"(shorter than {SHORT_EDGE_CM * 10:g} mm)", path + ("edges", k),
                            help="the repair `merge_short_edges` merges it into a neighbour"))
    with np.errstate(all="ignore"):
        outline = geometry.panel_outline(p)
    if not np.isfinite(outline).all():
        return out + [make("GSL410", f"{who}: its curves evaluate to non-finite points", path)]
    simple = shapely.is_valid(shapely.Polygon(outline))
    faces = [] if simple else _faces(outline)
    area = abs(geometry.signed_area(outline)) if simple else sum(f.area for f in faces)
    if area < MIN_AREA_CM2:
        return out + [make("GSL404", f"{who} encloses {area:.3g} cm² (less than {MIN_AREA_CM2:g} cm²)", path)]
    if not simple:
        out.append(_self_intersection(g, i, outline, faces, area))
    return out


def _faces(outline: np.ndarray) -> list:
    """The regions a crossing outline cuts the plane into."""
    ring = shapely.LineString(np.vstack([outline, outline[:1]]))
    return list(shapely.get_parts(shapely.polygonize([shapely.unary_union(ring)])))


def _self_intersection(g: Garment, i: int, outline: np.ndarray, faces: list, area: float) -> Diagnostic:
    """GSL403, or GSL411 when the largest correctly wound region of the crossing outline still
    holds all but LOBE_FRACTION of the area it encloses (the rest: holes, double layers, flaps
    pinched off; a figure-eight has two regions wound opposite ways) and no two edges run over
    each other."""
    who, path = panel_name(g, i), ("panels", i)
    sign = 1 if geometry.signed_area(outline) > 0 else -1
    right = [f.area for f in faces if _winding(outline, shapely.get_coordinates(f.representative_point())[0]) == sign]
    share = 1 - max(right, default=0.0) / area
    cross = _crossings(g, i)
    folds = [c for c in cross if c[3] > 10 * DUPLICATE_CM]
    if folds:  # zero-width spikes enclose no area but no mesh can follow them
        a, b, at, overlap = folds[0]
        return make("GSL403", f"{who}: edges {a} and {b} run over each other for {overlap:.2f} cm from "
                              f"({at[0]:.2f}, {at[1]:.2f}) cm; the outline doubles back on itself",
                    path + ("edges", a), help="the repair `drop_invalid_panels` removes the panel")
    where = (f"edges {cross[0][0]} and {cross[0][1]} cross near "
             f"({cross[0][2][0]:.2f}, {cross[0][2][1]:.2f}) cm" if cross else "the outline touches itself")
    epath = path + (("edges", cross[0][0]) if cross else ())
    if share <= LOBE_FRACTION:
        return make("GSL411", f"{who}: {where}; {share:.2%} of the enclosed area lies outside the panel's main "
                              f"region", epath)
    return make("GSL403", f"{who}: {where}; {share:.1%} of the enclosed area lies outside the panel's main region "
                          f"(holes, double layers, pieces pinched off)", epath,
                help="the repair `drop_invalid_panels` removes the panel")


def run(g: Garment) -> tuple[Garment, list[Diagnostic]]:
    return g, [d for i in range(len(g.panels)) for d in check_panel(g, i)]


PASS = Pass("panel_geometry", "analysis", run,
            "each panel is a simple polygon with area: vertex count, duplicates, short edges, "
            "self-intersection, area, coordinate range, finiteness")
