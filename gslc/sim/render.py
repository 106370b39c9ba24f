"""Pictures of draped garments: orthographic views drawn with matplotlib (headless Agg), triangles
painted back to front with Lambert shading. For documentation and debugging, not for speed."""
from __future__ import annotations

from pathlib import Path

import numpy as np

VIEWS = {  # view name → (right, up, towards the viewer) of the picture, in the y-up world
    "front": (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])),
    "back": (np.array([-1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, -1.0])),
    "side": (np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0])),
}
BODY_COLOUR = np.array([0.80, 0.80, 0.82])
CLOTH_COLOUR = np.array([0.20, 0.45, 0.80])


def _shaded(vertices, faces, colour, right, up, toward, both_sides):
    tri = vertices[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    light = toward * 0.8 + up * 0.5 + right * 0.3
    light /= np.linalg.norm(light)
    lam = n @ light
    lam = np.abs(lam) if both_sides else np.clip(lam, 0.0, 1.0)
    rgb = np.clip(colour[None, :] * (0.35 + 0.65 * lam[:, None]), 0, 1)
    xy = np.stack([tri @ right, tri @ up], axis=-1)
    depth = (tri @ toward).mean(axis=1)
    return xy, depth, rgb


def render_views(path: str | Path, body=None, garments=(), views=("front", "back"), title: str = "",
                 size: float = 4.0) -> None:
    """Write a PNG with one panel per view. body: a Body or None; garments: (vertices, faces) pairs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    from ..fileio import atomic_write_bytes
    import io

    fig, axes = plt.subplots(1, len(views), figsize=(size * len(views), size * 1.3), squeeze=False)
    pts = [np.asarray(v) for v, _ in garments] + ([body.vertices] if body is not None else [])
    allp = np.concatenate(pts) if pts else np.zeros((1, 3))
    for ax, view in zip(axes[0], views):
        right, up, toward = VIEWS[view]
        xys, depths, rgbs = [], [], []
        if body is not None:
            xy, dp, rgb = _shaded(body.vertices, body.faces, BODY_COLOUR, right, up, toward, False)
            keep = (np.cross(xy[:, 1] - xy[:, 0], xy[:, 2] - xy[:, 0]) > 0)  # back-face culling
            xys.append(xy[keep]); depths.append(dp[keep]); rgbs.append(rgb[keep])
        for v, f in garments:
            xy, dp, rgb = _shaded(np.asarray(v), np.asarray(f), CLOTH_COLOUR, right, up, toward, True)
            xys.append(xy); depths.append(dp); rgbs.append(rgb)
        if xys:
            xy, dp, rgb = np.concatenate(xys), np.concatenate(depths), np.concatenate(rgbs)
            order = np.argsort(dp)
            ax.add_collection(PolyCollection(xy[order], facecolors=rgb[order], edgecolors=rgb[order],
                                             linewidths=0.2))
        px, py = allp @ right, allp @ up
        pad = 5.0
        ax.set_xlim(px.min() - pad, px.max() + pad)
        ax.set_ylim(py.min() - pad, py.max() + pad)
        ax.set_aspect("equal")
        ax.set_axis_off()
        ax.set_title(view, fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
