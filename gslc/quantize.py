"""Snap an IR garment to the values its canonical text can hold, so that
parse(print(g)) == g exactly for a quantized g.

Curve parameters are re-expressed relative to the *quantized* end points before rounding:
this keeps the curve itself (not just its parameters) within the documented bound.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from .precision import COORD_DECIMALS, PARAM_DECIMALS
from .ir import Arc, Cubic, Garment, Line, Meta, Panel, Placement, Quadratic


def q_coord(x, scale: float):
    """A cm value (or array) as the text holds it: round(σ·x, 2) / σ."""
    return np.round(np.asarray(x, float) * scale, COORD_DECIMALS) / scale


def q_param(x: float) -> float:
    v = round(float(x), PARAM_DECIMALS)
    return 0.0 if v == 0 else v


def _re_expressed(rel, p0, p1, q0, q1) -> tuple[float, float]:
    """geometry.to_relative over (q0, q1) of geometry.to_absolute(rel) over (p0, p1), in plain
    floats (NumPy calls on 2-vectors cost more than their arithmetic) with geometry's operations
    in its order: to_absolute's p0 + u·d + v·perp(d) elementwise, and to_relative's dot products
    as NumPy's (BLAS ddot) sums two elements, x0·y0 + x1·y1 without a fused multiply-add. (ddot
    starts from 0.0, which only turns a -0.0 sum into 0.0; q_param makes every zero 0.0.)"""
    u, v = rel
    dx, dy = p1[0] - p0[0], p1[1] - p0[1]
    cx, cy = p0[0] + u * dx + v * -dy, p0[1] + u * dy + v * dx
    ex, ey = q1[0] - q0[0], q1[1] - q0[1]
    ee = ex * ex + ey * ey
    if ee == 0.0:
        return (0.0, 0.0)
    rx, ry = cx - q0[0], cy - q0[1]
    return ((rx * ex + ry * ey) / ee, (rx * -ey + ry * ex) / ee)


def _q_rel(rel, p0, p1, q0, q1) -> tuple[float, float]:
    u, v = _re_expressed(rel, p0, p1, q0, q1)
    return (q_param(u), q_param(v))


def quantize_edge(edge, p0, p1, q0, q1):
    """Edge over (p0, p1) re-expressed over the quantized ends (q0, q1), parameters rounded.
    The points are (x, y) pairs: NumPy rows or lists."""
    if isinstance(edge, Line) or (q0[0] == q1[0] and q0[1] == q1[1]):
        return edge
    if isinstance(edge, Quadratic):
        return Quadratic(_q_rel(edge.control, p0, p1, q0, q1), edge.label)
    if isinstance(edge, Cubic):
        return Cubic(_q_rel(edge.control1, p0, p1, q0, q1), _q_rel(edge.control2, p0, p1, q0, q1), edge.label)
    if isinstance(edge, Arc):
        # keep the absolute height of the arc over its chord
        chord_p = float(np.hypot(p1[0] - p0[0], p1[1] - p0[1]))
        chord_q = float(np.hypot(q1[0] - q0[0], q1[1] - q0[1]))
        s = q_param(edge.sagitta * chord_p / chord_q)
        return Arc(s, s > 0.5, edge.right, edge.label)
    raise TypeError(edge)


def quantize_panel(p: Panel, meta: Meta) -> Panel:
    return _quantize_panels((p,), meta)[0]


def _quantize_panels(panels, meta: Meta) -> list[Panel]:
    """quantize_panel of each panel, with one NumPy rounding for all their vertices and one for
    all their placements (elementwise, so the values of per-panel calls, which cost more than
    the numbers)."""
    if not panels:
        return []
    v_all = np.concatenate([p.vertices for p in panels])
    qv_all = q_coord(v_all, meta.scale)
    k = meta.scale / meta.w_ref
    kinv = meta.w_ref / meta.scale
    places = np.round([(t[0] * k, t[1] * k, t[2], *r) for t, r in ((p.placement.translation, p.placement.rotation)
                                                                   for p in panels)], COORD_DECIMALS).tolist()
    curved = any(not isinstance(e, Line) for p in panels for e in p.edges)
    vl, ql = (v_all.tolist(), qv_all.tolist()) if curved else (None, None)
    out, at = [], 0
    for p, (tx, ty, tz, *rq) in zip(panels, places):
        n = len(p.vertices)
        edges = p.edges if not curved else tuple(
            e if isinstance(e, Line) else
            quantize_edge(e, vl[at + i], vl[at + (i + 1) % n], ql[at + i], ql[at + (i + 1) % n])
            for i, e in enumerate(p.edges))
        out.append(Panel(p.name, qv_all[at:at + n], edges, Placement((tx * kinv, ty * kinv, tz), tuple(rq)), p.label))
        at += n
    return out


def quantize(g: Garment) -> Garment:
    m = g.meta
    meta = replace(m, scale=round(m.scale, COORD_DECIMALS), w_ref=round(m.w_ref, COORD_DECIMALS))
    return replace(g, panels=tuple(_quantize_panels(g.panels, meta)), meta=meta).canonical()
