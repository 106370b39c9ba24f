"""Analysis: curve parameters describe a curve that can exist and stays near its edge."""
from __future__ import annotations

import math

from ..diagnostics import Diagnostic, make
from ..precision import PARAM_DECIMALS
from ..ir import Arc, Cubic, Garment, Quadratic
from . import Pass
from ._shared import HUGE, edge_name, edge_params

CONTROL_LIMIT = 3.0  # chord lengths between a Bézier control point and the chord (shared data: < 0.95)
SAGITTA_LIMIT = 20.0  # an arc's height over its chord, in chord lengths (shared data: < 6.3)


def control_offset(uv) -> float:
    """Distance of a relative control point (u, v) from the chord segment, in chord lengths."""
    u, v = uv
    return math.hypot(u - min(max(u, 0.0), 1.0), v)


def edge_diagnostics(g: Garment, i: int, e: int) -> list[Diagnostic]:
    edge = g.panels[i].edges[e]
    if not isinstance(edge, (Quadratic, Cubic, Arc)):  # no parameters (a line): nothing to check
        return []
    who, path = edge_name(g, i, e), ("panels", i, "edges", e, "params")
    if not all(abs(x) < HUGE for x in edge_params(edge)):
        return [make("GSL410", f"{who}: a curve parameter is NaN, infinite or astronomically large", path)]
    if isinstance(edge, (Quadratic, Cubic)):
        controls = [edge.control] if isinstance(edge, Quadratic) else [edge.control1, edge.control2]
        far = max(control_offset(c) for c in controls)
        if far > CONTROL_LIMIT:
            return [make("GSL406", f"{who}: a control point lies {far:.3g} chord lengths off the chord "
                                   f"(limit {CONTROL_LIMIT:g})", path, help="the repair `clamp_outliers` clamps it")]
    if isinstance(edge, Arc):
        s = edge.sagitta
        if s <= 0:
            return [make("GSL407", f"{who}: the arc's sagitta is {s:g}; it must be positive", path + (0,),
                         help="the repair `clamp_outliers` makes the edge straight")]
        out = []
        if s > SAGITTA_LIMIT:
            out.append(make("GSL406", f"{who}: the arc rises {s:.3g} chord lengths over its chord "
                                      f"(limit {SAGITTA_LIMIT:g})", path + (0,),
                            help="the repair `clamp_outliers` clamps it"))
        if edge.large_arc != (s > 0.5) and abs(s - 0.5) > 10 ** -PARAM_DECIMALS:
            out.append(make("GSL212", f"{who}: large_arc = {int(edge.large_arc)} but the sagitta is {s:g}",
                            path + (1,), help="the repair `clamp_outliers` sets it from the sagitta"))
        return out
    return []


def check_edges(g: Garment, i: int) -> list[Diagnostic]:
    return [d for e in range(len(g.panels[i].edges)) for d in edge_diagnostics(g, i, e)]


def run(g: Garment) -> tuple[Garment, list[Diagnostic]]:
    return g, [d for i in range(len(g.panels)) for d in check_edges(g, i)]


PASS = Pass("curve_params", "analysis", run,
            "curve parameters are finite, Bézier controls stay within 3 chord lengths of the chord, "
            "arcs have a positive sagitta (at most 20) and a matching large_arc flag")
