"""Repair: numbers outside their documented range are brought back into it.

- a curve parameter that is NaN or infinite, or an arc with a sagitta <= 0: the edge becomes a
  straight line (the limit of a flattening curve);
- a Bézier control point further than `curve_params.CONTROL_LIMIT` chord lengths from the
  chord is pulled toward its nearest chord point to that distance; an arc's sagitta above
  `curve_params.SAGITTA_LIMIT` is clamped to it;
- an arc's large_arc flag is set from its sagitta (the flag is redundant);
- a vertex or translation coordinate beyond `panel_geometry.MAX_COORD_CM` is clamped to it;
- a rotation angle beyond ±360° is wrapped into (-180°, 180°] (the same rotation).
NaN or infinite vertices and placements are left to `drop_invalid_panels`."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..diagnostics import Diagnostic, make
from ..ir import Arc, Cubic, Garment, Line, Quadratic
from . import Pass
from ._shared import edge_name, edge_params, panel_name
from .curve_params import CONTROL_LIMIT, SAGITTA_LIMIT, control_offset
from .panel_geometry import MAX_COORD_CM


INSIDE = 1 - 1e-3  # clamp a hair inside a limit, so that rounding the result cannot cross it again


def _clamp_control(uv) -> tuple[float, float]:
    d = control_offset(uv)
    if d <= CONTROL_LIMIT:
        return uv
    foot = min(max(uv[0], 0.0), 1.0)
    k = CONTROL_LIMIT * INSIDE / d
    return (foot + (uv[0] - foot) * k, uv[1] * k)


def clamp_edge(edge):
    """(clamped edge, what changed) — what is None when the edge is in range."""
    if not all(math.isfinite(x) for x in edge_params(edge)):
        return Line(edge.label), "a non-finite curve parameter: made straight"
    if isinstance(edge, Arc):
        if edge.sagitta <= 0:
            return Line(edge.label), f"sagitta {edge.sagitta:g} <= 0: made straight"
        if edge.sagitta > SAGITTA_LIMIT:
            return replace(edge, sagitta=SAGITTA_LIMIT * INSIDE, large_arc=True), \
                f"sagitta {edge.sagitta:g} clamped to {SAGITTA_LIMIT * INSIDE:g}"
        if edge.large_arc != (edge.sagitta > 0.5):
            return replace(edge, large_arc=edge.sagitta > 0.5), \
                f"large_arc set to {int(edge.sagitta > 0.5)} for sagitta {edge.sagitta:g}"
    if isinstance(edge, Quadratic) and _clamp_control(edge.control) != edge.control:
        c = _clamp_control(edge.control)
        return replace(edge, control=c), f"control {_pt(edge.control)} clamped to {_pt(c)}"
    if isinstance(edge, Cubic):
        c1, c2 = _clamp_control(edge.control1), _clamp_control(edge.control2)
        if (c1, c2) != (edge.control1, edge.control2):
            return replace(edge, control1=c1, control2=c2), \
                f"controls {_pt(edge.control1)}, {_pt(edge.control2)} clamped to {_pt(c1)}, {_pt(c2)}"
    return edge, None


def _pt(uv) -> str:
    return f"({uv[0]:.5g}, {uv[1]:.5g})"


def _wrap(a: float) -> float:
    return a - 360.0 * math.ceil((a - 180.0) / 360.0) if abs(a) > 360.0 else a


def run(g: Garment) -> tuple[Garment, list[Diagnostic]]:
    diags, panels = [], []
    for i, p in enumerate(g.panels):
        edges = []
        for e, edge in enumerate(p.edges):
            new, what = clamp_edge(edge)
            if what:
                diags.append(make("GSL606", f"{edge_name(g, i, e)}: {what}", ("panels", i, "edges", e, "params"),
                                  fix=what))
            edges.append(new)
        v = p.vertices
        if np.isfinite(v).all() and (np.abs(v) > MAX_COORD_CM).any():
            diags.append(make("GSL606", f"{panel_name(g, i)}: vertex coordinates up to {np.abs(v).max():g} cm clamped "
                                        f"to ±{MAX_COORD_CM:g} cm", ("panels", i, "vertices"),
                              fix=f"clamped to ±{MAX_COORD_CM:g} cm"))
            v = np.clip(v, -MAX_COORD_CM, MAX_COORD_CM)
        t, r = p.placement.translation, p.placement.rotation
        t2 = tuple(float(np.clip(x, -MAX_COORD_CM, MAX_COORD_CM)) if math.isfinite(x) else x for x in t)
        r2 = tuple(_wrap(x) if math.isfinite(x) else x for x in r)
        if t2 != tuple(t):
            diags.append(make("GSL606", f"{panel_name(g, i)}: translation {list(t)} clamped to {list(t2)}",
                              ("panels", i, "translation"), fix=f"translation = {list(t2)}"))
        if r2 != tuple(r):
            diags.append(make("GSL606", f"{panel_name(g, i)}: rotation {list(r)} wrapped to {list(r2)}",
                              ("panels", i, "rotation"), fix=f"rotation = {list(r2)}"))
        panels.append(replace(p, vertices=v, edges=tuple(edges), placement=replace(p.placement, translation=t2, rotation=r2)))
    if not diags:
        return g, []
    return replace(g, panels=tuple(panels)), diags


PASS = Pass("clamp_outliers", "repair", run,
            "curve parameters, coordinates and rotations outside their documented range are clamped, "
            "impossible curves made straight")
