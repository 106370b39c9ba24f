"""Analysis: each panel's edge loop faces out of the garment.

A loop's normal is sign(signed area)·R·ẑ (R: the panel's rotation, intrinsic XYZ Euler). On
the shared data, front panels (t_z >= 0) run counter-clockwise and unrotated back panels
clockwise, while panels turned about y differ; what holds for every one of the 1591 panels is
that the normal points away from the garment's vertical axis: the cosine between the normal
and the horizontal direction from the axis to the panel's centre is at least 0.24."""
from __future__ import annotations

import numpy as np

from .. import geometry
from ..diagnostics import Diagnostic, make
from ..ir import Garment
from . import Pass
from ._shared import garment_axis, is_well_formed, loop_normal, panel_name, to_world

AXIS_MIN_CM = 1.0  # a panel centred this close to the axis has no outward direction
UNAMBIGUOUS_COS = 0.2  # `fix_orientation` reverses only loops facing inward at least this clearly


def facing(g: Garment) -> dict[int, float]:
    """Panel position → cosine between its loop normal and its outward direction, for
    well-formed panels away from the axis."""
    axis = garment_axis(g)
    out = {}
    if axis is None:
        return out
    for i, p in enumerate(g.panels):
        if not is_well_formed(p):
            continue
        centre = to_world(p, geometry.panel_outline(p)).mean(axis=0)
        outward = np.array([centre[0] - axis[0], 0.0, centre[2] - axis[1]])
        dist = float(np.hypot(outward[0], outward[2]))
        if dist < AXIS_MIN_CM:
            continue
        out[i] = float(loop_normal(p) @ outward / dist)
    return out


def run(g: Garment) -> tuple[Garment, list[Diagnostic]]:
    diags = []
    for i, cos in facing(g).items():
        if cos >= 0:
            continue
        p = g.panels[i]
        turn = "counter-clockwise" if geometry.signed_area(geometry.panel_outline(p)) > 0 else "clockwise"
        fixable = cos <= -UNAMBIGUOUS_COS
        diags.append(make(
            "GSL405", f"{panel_name(g, i)} ({p.side}, rotation {[round(a, 2) + 0.0 for a in p.placement.rotation]}): its {turn} loop "
                      f"faces into the garment (cosine {cos:.2f} between its normal and the outward direction)",
            ("panels", i, "vertices"),
            help=("the repair `fix_orientation` reverses the loop" if fixable else
                  f"too close to sideways to reverse automatically (|cosine| < {UNAMBIGUOUS_COS:g})")))
    return g, diags


PASS = Pass("loop_orientation", "analysis", run,
            "each panel's loop normal, sign(signed area)·R·ẑ, points away from the garment's vertical axis")
