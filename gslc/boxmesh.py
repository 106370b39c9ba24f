"""BoxMesh: the lowered, simulation-ready garment (the contract between `gslc.lower` and
`gslc.sim`, metrics and rendering). All arrays are NumPy; lengths in cm; world frame y-up.

Two seam modes:
- merged: stitched boundary vertices are one vertex; `seam_pairs` is empty.
- unmerged: every panel keeps its own vertices; `seam_pairs` lists the (i, j) vertex pairs a
  simulator must sew together.
In both modes `face_rest` holds each triangle's corner positions in its panel's 2D frame, so
rest lengths stay those of the flat pattern even where a merged vertex belongs to two panels.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class BoxMesh:
    vertices: np.ndarray  # (V, 3) float64, world cm
    faces: np.ndarray  # (F, 3) int64, counter-clockwise seen from the panel's outward side
    face_rest: np.ndarray  # (F, 3, 2) float64: corners in the panel's 2D frame (cm)
    uv: np.ndarray  # (V, 2) float64: 2D pattern position of each vertex (first panel's, if merged)
    vertex_panel: np.ndarray  # (V,) int64: panel index (into panel_names) that owns the vertex
    face_panel: np.ndarray  # (F,) int64
    vertex_label: np.ndarray  # (V,) int64: index into `labels` of the edge label, -1 for none
    seam_pairs: np.ndarray  # (K, 2) int64: vertices to sew (unmerged); empty when merged
    panel_names: tuple[str, ...]
    labels: tuple[str, ...] = ()
    # each panel's label ("" for none): GarmentCode's body / leg / arm, the body part it dresses
    panel_labels: tuple[str, ...] = ()
    merged: bool = True
    resolution: float = 1.0  # target edge length, cm
    boundary: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # (V,) on a panel outline

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    def label_mask(self, label: str) -> np.ndarray:
        """Vertices on edges with this label (e.g. `lower_interface`)."""
        if label not in self.labels:
            return np.zeros(len(self.vertices), dtype=bool)
        return self.vertex_label == self.labels.index(label)
