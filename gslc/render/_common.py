"""What the 2D and 3D pictures share: panel colours, the result record, and saving one figure
to several files (rendered to bytes in memory, then written atomically)."""
from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import numpy as np

from ..fileio import atomic_write_bytes

FIGURE_FORMATS = ("svg", "png", "pdf")


@dataclass(frozen=True)
class Picture:
    """What a render wrote: the files, the figure size in inches and the PNG resolution."""

    paths: tuple[Path, ...]
    size_in: tuple[float, float]
    dpi: float
    scale: int | None = None  # 2D sheets: drawn at 1:scale (cm of figure per cm of fabric)
    sheet_cm: tuple[float, float] | None = None  # 2D sheets: the sheet's extent in fabric cm

    @property
    def pixels(self) -> tuple[int, int]:
        """(width, height) of the PNG files."""
        return int(round(self.size_in[0] * self.dpi)), int(round(self.size_in[1] * self.dpi))


def panel_colours(n: int) -> np.ndarray:
    """(n, 3) RGB in [0, 1]: panel k's colour, the same in the 2D sheet, the 3D views and GLB.
    tab20's strong colours first, then its light ones, then again."""
    from matplotlib import colormaps

    tab20 = np.asarray(colormaps["tab20"].colors)
    order = np.concatenate([tab20[0::2], tab20[1::2]])
    return order[np.arange(n) % len(order)] if n else np.zeros((0, 3))


def output_format(path: str | Path, allowed: Iterable[str]) -> str:
    fmt = Path(path).suffix.lower().lstrip(".")
    allowed = tuple(allowed)
    if fmt not in allowed:
        raise ValueError(f"{path}: cannot write .{fmt or '(no suffix)'} here (one of "
                         f"{', '.join('.' + a for a in allowed)})")
    return fmt


def figure_bytes(fig, fmt: str, dpi: float) -> bytes:
    """One figure as SVG, PNG or PDF bytes; SVG keeps text as text and carries no date, so
    the same garment gives the same file."""
    import matplotlib

    buf = io.BytesIO()
    metadata = {"Date": None} if fmt in ("svg", "pdf") else None
    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": "gslc"}):
        fig.savefig(buf, format=fmt, dpi=dpi, metadata=metadata)
    return buf.getvalue()


def save_figure(fig, paths, dpi: float) -> tuple[Path, ...]:
    """Render the figure once per path (format from the suffix), all in memory first, so a
    failure writes nothing; then write each file atomically."""
    paths = tuple(Path(p) for p in ([paths] if isinstance(paths, (str, Path)) else paths))
    blobs = [(p, figure_bytes(fig, output_format(p, FIGURE_FORMATS), dpi)) for p in paths]
    for p, data in blobs:
        atomic_write_bytes(p, data)
    return paths
