"""Snap an IR garment to the values its canonical text can hold, so that
parse(print(g)) == g exactly for a quantized g.

Curve parameters are re-expressed relative to the *quantized* end points before rounding:
this keeps the curve itself (not just its parameters) within the documented bound.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from . import geometry
from .precision import COORD_DECIMALS, PARAM_DECIMALS
from .ir import Arc, Cubic, Garment, Line, Meta, Panel, Placement, Quadratic


def q_coord(x, scale: float):
    """A cm value (or array) as the text holds it: round(σ·x, 2) / σ."""
    return np.round(np.asarray(x, float) * scale, COORD_DECIMALS) / scale


def q_param(x: float) -> float:
    v = round(float(x), PARAM_DECIMALS)
    return 0.0 if v == 0 else v


def _q_rel(rel, p0, p1, q0, q1) -> tuple[float, float]:
    c = geometry.to_absolute(rel, p0, p1)
    u, v = geometry.to_relative(c, q0, q1)
    return (q_param(u), q_param(v))


def quantize_edge(edge, p0, p1, q0, q1):
    """Edge over (p0, p1) re-expressed over the quantized ends (q0, q1), parameters rounded."""
    if isinstance(edge, Line) or (q0[0] == q1[0] and q0[1] == q1[1]):
        return edge
    if isinstance(edge, Quadratic):
        return replace(edge, control=_q_rel(edge.control, p0, p1, q0, q1))
    if isinstance(edge, Cubic):
        return replace(edge, control1=_q_rel(edge.control1, p0, p1, q0, q1),
                       control2=_q_rel(edge.control2, p0, p1, q0, q1))
    if isinstance(edge, Arc):
        # keep the absolute height of the arc over its chord
        chord_p = float(np.hypot(*(p1 - p0)))
        chord_q = float(np.hypot(*(q1 - q0)))
        s = q_param(edge.sagitta * chord_p / chord_q)
        return replace(edge, sagitta=s, large_arc=s > 0.5)
    raise TypeError(edge)


def quantize_panel(p: Panel, meta: Meta) -> Panel:
    v = p.vertices
    qv = q_coord(v, meta.scale)
    n = len(v)
    edges = tuple(e if isinstance(e, Line) else quantize_edge(e, v[i], v[(i + 1) % n], qv[i], qv[(i + 1) % n])
                  for i, e in enumerate(p.edges))
    t, r = p.placement.translation, p.placement.rotation
    k = meta.scale / meta.w_ref
    kinv = meta.w_ref / meta.scale
    # one np.round for the six numbers (elementwise, so the values of six scalar calls)
    tx, ty, tz, *rq = np.round([t[0] * k, t[1] * k, t[2], *r], COORD_DECIMALS).tolist()
    tq, rq = (tx * kinv, ty * kinv, tz), tuple(rq)
    return Panel(p.name, qv, edges, Placement(tq, rq), p.label)


def quantize(g: Garment) -> Garment:
    m = g.meta
    meta = replace(m, scale=round(m.scale, COORD_DECIMALS), w_ref=round(m.w_ref, COORD_DECIMALS))
    return replace(g, panels=tuple(quantize_panel(p, meta) for p in g.panels), meta=meta).canonical()
