"""Helpers the pass modules share (this module is not a pass): how diagnostics name things,
3D placement, and the one edge-collapsing primitive the repairs use.

Diagnostic paths index the garment a pass is given: for a document read from text that is the
document's own order, for canonical garments (encode, quantize, repair output) canonical order.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from .. import geometry
from ..ir import Arc, Cubic, EdgeRef, Garment, Panel, Quadratic, Stitch
from ..quantize import quantize_edge


def panel_name(g: Garment, i: int) -> str:
    return f"panel {g.panels[i].name!r} (id {i + 1})"


def edge_name(g: Garment, i: int, e: int) -> str:
    return f"edge {e} of panel {g.panels[i].name!r} (id {i + 1})"


def ref_name(r: EdgeRef) -> str:
    return f"edge {r.edge} of panel {r.panel!r}"


def edge_params(edge) -> list[float]:
    if isinstance(edge, Quadratic):
        return list(edge.control)
    if isinstance(edge, Cubic):
        return [*edge.control1, *edge.control2]
    if isinstance(edge, Arc):
        return [edge.sagitta]
    return []


HUGE = 1e12  # beyond this, products of coordinates overflow before any check can measure them


def is_finite(p: Panel) -> bool:
    """Vertices, placement and curve parameters are finite numbers below HUGE."""
    nums = [*p.placement.translation, *p.placement.rotation]
    for e in p.edges:
        nums += edge_params(e)
    every = np.concatenate([p.vertices.ravel(), np.asarray(nums, float)])
    return bool((np.abs(every) < HUGE).all())  # False for NaN too


def is_well_formed(p: Panel) -> bool:
    """One edge per vertex, at least 3 vertices, all numbers finite: the geometry is defined."""
    return len(p.edges) == len(p.vertices) >= 3 and is_finite(p)


def edge_length(p: Panel, e: int) -> float:
    return geometry.length(p.edges[e], *p.edge_endpoints(e))


def rotation_matrix(p: Panel) -> np.ndarray:
    """R of the panel's rotation read as intrinsic XYZ Euler angles (GarmentCode's programs),
    the lowering's placement."""
    return geometry.rotation_matrix(p.placement.rotation)


def to_world(p: Panel, pts: np.ndarray) -> np.ndarray:
    """(n, 2) panel-local cm → (n, 3) world cm, as the lowering places them."""
    return geometry.place(pts, p.placement)


def loop_normal(p: Panel) -> np.ndarray:
    """sign(signed area)·R·ẑ: the side the panel's loop faces in 3D."""
    return geometry.outward_normal(p.placement, geometry.signed_area(geometry.panel_outline(p)))


def garment_axis(g: Garment) -> np.ndarray | None:
    """(x, z) of the garment's vertical axis: the centre of the bounding box of every
    well-formed panel's placed outline (a mean would lean toward panels with many curves)."""
    pts = [to_world(p, geometry.panel_outline(p)) for p in g.panels if is_well_formed(p)]
    if not pts:
        return None
    allp = np.concatenate(pts)
    c = (allp.min(axis=0) + allp.max(axis=0)) / 2
    return c[[0, 2]]


def stitch_refs_ok(g: Garment, s: Stitch, index: dict[str, int] | None = None) -> bool:
    """Both ends name an existing panel's existing edge (`index`: g.panel_index(), if at hand)."""
    index = g.panel_index() if index is None else index
    return all(r.panel in index and 0 <= r.edge < len(g.panels[index[r.panel]].edges) for r in (s.a, s.b))


def collapse_edge(p: Panel, e: int, keep_start: bool) -> tuple[Panel, dict[int, int | None]]:
    """Remove edge e by merging its two end vertices into one, at its start (keep_start) or end.
    The neighbour that loses its end point keeps its curve (absolute control points, an arc's
    height) over the moved end. Returns the new panel and old edge index → new (None: removed)."""
    v = p.vertices.copy()
    n = len(v)
    merged = v[e] if keep_start else v[(e + 1) % n]
    prev_i, next_i = (e - 1) % n, (e + 1) % n
    edges = list(p.edges)
    edges[prev_i] = quantize_edge(edges[prev_i], v[prev_i], v[e], v[prev_i], merged)
    edges[next_i] = quantize_edge(edges[next_i], v[next_i], v[(next_i + 1) % n], merged, v[(next_i + 1) % n])
    if e < n - 1:
        v[e] = merged
        v = np.delete(v, e + 1, axis=0)
    else:  # the closing edge: vertex 0 takes the merged position, the last vertex goes
        v[0] = merged
        v = np.delete(v, n - 1, axis=0)
    del edges[e]
    index = {i: (i if i < e else None if i == e else i - 1) for i in range(n)}
    return replace(p, vertices=v, edges=tuple(edges)), index


def reindex_stitches(stitches, panel: str, index: dict[int, int | None]) -> tuple[list[Stitch], list[int]]:
    """Stitches with the given panel's edge indices mapped; returns (kept, positions dropped
    because an end's edge was removed)."""
    kept, dropped = [], []
    for k, s in enumerate(stitches):
        ends = []
        for r in (s.a, s.b):
            if r.panel == panel and r.edge in index:
                ends.append(None if index[r.edge] is None else EdgeRef(panel, index[r.edge]))
            else:
                ends.append(r)
        if None in ends:
            dropped.append(k)
        else:
            kept.append(Stitch(ends[0], ends[1], s.right_wrong))
    return kept, dropped


def collapse_until_clean(g: Garment, choose) -> tuple[Garment, list]:
    """Repeatedly collapse, panel by panel, the edge `choose(g, i, panel)` names, until it names
    none: choose returns None, or (edge, keep_start, report) where report(lost) makes the
    diagnostic (`lost` says which stitches on the edge were dropped). Stitches are re-indexed."""
    diags = []
    for i in range(len(g.panels)):
        while True:
            p = g.panels[i]
            n = len(p.vertices)
            if n <= 3 or len(p.edges) != n or not is_finite(p):
                break
            choice = choose(g, i, p)
            if choice is None:
                break
            e, keep_start, report = choice
            new, index = collapse_edge(p, e, keep_start)
            stitches, dropped = reindex_stitches(g.stitches, p.name, index)
            diags.append(report(f"; stitch {', '.join(str(k + 1) for k in dropped)} on it dropped" if dropped else ""))
            g = replace(g, panels=g.panels[:i] + (new,) + g.panels[i + 1:], stitches=tuple(stitches))
    return g, diags
