"""Pictures of every stage: the 2D pattern sheet (`render_pattern`: SVG, PNG, PDF) and 3D views
of a box mesh or a draped mesh (`render_mesh`: PNG from the front and the back; GLB with
per-panel vertex colours). matplotlib (headless, no pyplot) draws; trimesh reads meshes and
writes GLB. See docs/render.md."""
from __future__ import annotations

from ._common import Picture, panel_colours
from .mesh import Surface, glb_bytes, load_surface, mesh_figure, render_mesh, surface
from .pattern import SheetLayout, diagnostic_marks, pattern_figure, pattern_layout, render_pattern

__all__ = ["Picture", "SheetLayout", "Surface", "diagnostic_marks", "glb_bytes", "load_surface", "mesh_figure",
           "panel_colours", "pattern_figure", "pattern_layout", "render_mesh", "render_pattern", "surface"]
