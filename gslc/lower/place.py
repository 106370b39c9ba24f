"""3D placement of panel-local 2D points: world = R · (x, y, 0) + t.

R comes from the panel's rotation (degrees about x, y, z) read as intrinsic XYZ Euler angles,
R = Rx · Ry · Rz (scipy `Rotation.from_euler("XYZ", rotation, degrees=True)`), which is what
GarmentCode's garment programs write. rotation_order="mesher" reads the same angles the way
GarmentCode's box mesher does, R = Rz · Ry · Rx (extrinsic xyz). The two agree whenever at most
one angle is non-zero. Built with NumPy, not scipy, to keep scipy's import off `gslc lower`.
"""
from __future__ import annotations

import math

import numpy as np

from ..ir import Placement

ROTATION_ORDERS = ("xyz", "mesher")


def _axis_rotation(axis: int, degrees: float) -> np.ndarray:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def rotation_matrix(rotation, order: str = "xyz") -> np.ndarray:
    """(3, 3) rotation matrix of (rx, ry, rz) degrees; see the module docstring for `order`."""
    if order not in ROTATION_ORDERS:
        raise ValueError(f"rotation_order must be one of {ROTATION_ORDERS}, not {order!r}")
    rx, ry, rz = (_axis_rotation(k, float(a)) for k, a in enumerate(rotation))
    return rx @ ry @ rz if order == "xyz" else rz @ ry @ rx


def place(points: np.ndarray, placement: Placement, order: str = "xyz") -> np.ndarray:
    """(n, 2) panel-local cm → (n, 3) world cm."""
    r = rotation_matrix(placement.rotation, order)
    return points @ r[:, :2].T + np.asarray(placement.translation, float)


def outward_normal(placement: Placement, loop_sign: float, order: str = "xyz") -> np.ndarray:
    """The panel's outward normal: the loop orientation (sign of its signed area) times R · ẑ."""
    return np.sign(loop_sign) * rotation_matrix(placement.rotation, order)[:, 2]
