"""The IR: the one data model every stage reads and writes.

Units are centimetres in each panel's own 2D frame (y up) and degrees for rotations. GSL's
scale factor σ and translation normalization W_ref exist only in the text form
(`gslc.document`); the IR always holds plain cm.

IR objects are treated as immutable: passes return new objects (`dataclasses.replace`).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Union

import numpy as np

FORMAT_VERSION = "1.0"
DEFAULT_SCALE = 2.5
DEFAULT_SAMPLES = 8
DEFAULT_W_REF = 10.0


@dataclass(frozen=True)
class Line:
    label: str | None = None
    kind = "line"


@dataclass(frozen=True)
class Quadratic:
    """Control point c = p0 + u·(p1−p0) + v·perp(p1−p0), perp(d) = (−d_y, d_x)."""

    control: tuple[float, float]
    label: str | None = None
    kind = "quadratic"


@dataclass(frozen=True)
class Cubic:
    """Two control points, each relative to the chord like Quadratic.control."""

    control1: tuple[float, float]
    control2: tuple[float, float]
    label: str | None = None
    kind = "cubic"


@dataclass(frozen=True)
class Arc:
    """A circular arc through both ends of the edge.

    sagitta: the arc's height over the chord midpoint divided by the chord length (> 0; a
    semicircle has 0.5). large_arc: the arc is longer than a semicircle (sagitta > 0.5).
    right: the arc bulges to the right of the direction start → end.
    """

    sagitta: float
    large_arc: bool
    right: bool
    label: str | None = None
    kind = "circle"


Edge = Union[Line, Quadratic, Cubic, Arc]
EDGE_KINDS = ("line", "quadratic", "cubic", "circle")


@dataclass(frozen=True)
class Placement:
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)  # cm
    rotation: tuple[float, float, float] = (0.0, 0.0, 0.0)  # degrees, as GarmentCode writes them


@dataclass(frozen=True, eq=False)
class Panel:
    name: str
    vertices: np.ndarray  # (n, 2) float64, cm
    edges: tuple[Edge, ...]  # edge i runs from vertex i to vertex (i + 1) % n
    placement: Placement = Placement()
    label: str | None = None

    def __post_init__(self):
        v = np.asarray(self.vertices, dtype=np.float64).reshape(-1, 2)
        v.setflags(write=False)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "edges", tuple(self.edges))

    @property
    def side(self) -> str:
        return "front" if self.placement.translation[2] >= 0 else "back"

    def edge_endpoints(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.vertices)
        return self.vertices[i], self.vertices[(i + 1) % n]

    def __eq__(self, other):
        if not isinstance(other, Panel):
            return NotImplemented
        return (self.name == other.name and self.label == other.label
                and self.placement == other.placement and self.edges == other.edges
                and self.vertices.shape == other.vertices.shape
                and bool(np.array_equal(self.vertices, other.vertices)))

    __hash__ = None


@dataclass(frozen=True, order=True)
class EdgeRef:
    panel: str
    edge: int


@dataclass(frozen=True)
class Stitch:
    """Two edges sewn together. By default edge a's end meets edge b's start (GarmentCode's
    reversed pairing); with right_wrong, start meets start."""

    a: EdgeRef
    b: EdgeRef
    right_wrong: bool = False


@dataclass(frozen=True)
class Meta:
    scale: float = DEFAULT_SCALE  # σ: text coordinates are σ · cm
    samples: int = DEFAULT_SAMPLES  # N_s sample points on each curved edge
    w_ref: float = DEFAULT_W_REF  # translations (t_x, t_y) are stored as t · σ / W_ref
    version: str = FORMAT_VERSION


@dataclass(frozen=True)
class Garment:
    panels: tuple[Panel, ...]
    stitches: tuple[Stitch, ...] = ()
    meta: Meta = Meta()

    def __post_init__(self):
        object.__setattr__(self, "panels", tuple(self.panels))
        object.__setattr__(self, "stitches", tuple(self.stitches))

    def panel(self, name: str) -> Panel:
        for p in self.panels:
            if p.name == name:
                return p
        raise KeyError(name)

    def panel_index(self) -> dict[str, int]:
        """Panel name → 0-based position (GSL ids are position + 1)."""
        return {p.name: i for i, p in enumerate(self.panels)}

    def canonical(self) -> "Garment":
        """Panels sorted by name; each stitch with its smaller end first; stitches sorted."""
        panels = tuple(sorted(self.panels, key=lambda p: p.name))
        order = {p.name: i for i, p in enumerate(panels)}
        rest = len(order)
        keyed = []  # (key of the smaller end, of the other, right_wrong, stitch): each key made once
        for s in self.stitches:
            ka, kb = (order.get(s.a.panel, rest), s.a.edge), (order.get(s.b.panel, rest), s.b.edge)
            keyed.append((ka, kb, s.right_wrong, s) if ka <= kb else
                         (kb, ka, s.right_wrong, Stitch(s.b, s.a, s.right_wrong)))
        keyed.sort(key=lambda k: k[:3])
        return replace(self, panels=panels, stitches=tuple(k[3] for k in keyed))


def with_label(edge: Edge, label: str | None) -> Edge:
    return replace(edge, label=label)
