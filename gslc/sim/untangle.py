"""Untangling: cloth that has passed through itself is moved back the way it came.

Self contact keeps each vertex on the side of a layer it was on at the start of a substep, so a
crossing that forms (mostly while sewing, when panels swing round the body) is kept, not undone:
a sleeve end poked through the torso stays there. This step finds such crossings and undoes them.

The cloth edges that cross a cloth triangle (kernels.self_crossings) are where the intersection
contours pass through the layers. Cut along them, the cloth falls apart into its main part and
the islands the contours enclose: the sleeve end beyond the torso, the disc of torso inside the
sleeve. Like Baraff, Witkin & Kass ("Untangling cloth", SIGGRAPH 2003) the side of a contour that
is not the main part is taken to be on the wrong side; like Volino & Magnenat-Thalmann ("Resolving
surface collisions through intersection contour minimization", SIGGRAPH 2006) an island is then
moved as one, along the direction that shortens its contour: back through the triangles its
boundary edges cross, along their normals, signed by the side the island is on. An island whose
boundary normals cancel (a disc cut out of a slab by a tube around it) gets no direction; the
other side of the same contour (the tube's end) moves instead.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components


class Islands:
    """One garment's panels, set up once, for finding the islands its crossing edges cut off,
    again and again as the garment moves.

    Panel by panel, not across seams: contours that reach a seam rarely close in the cloth's edge
    graph (near a seam, triangles next to a vertex's sewn partner are not tested for crossings,
    so the contour has gaps there), and the sewn vertex pairs then join every island to the rest
    (rand_CASSSLSLV3 at 3 cm: 122 crossing edges, no island across the whole garment; panel by
    panel, pieces of 5–28 vertices cut off panels of 186–896)."""

    def __init__(self, n_vertices: int, edges: np.ndarray, panel: np.ndarray):
        self.n, self.edges = n_vertices, np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        self.panel = np.asarray(panel, dtype=np.int64)
        self.panel_size = np.bincount(self.panel)
        # both directions of every edge, sorted by their first vertex (a CSR adjacency), and the
        # edge each entry came from: a cut drops entries without sorting again
        src = np.concatenate([self.edges[:, 0], self.edges[:, 1]])
        order = np.argsort(src, kind="stable")
        self.src = src[order]
        self.dst = np.concatenate([self.edges[:, 1], self.edges[:, 0]])[order].astype(np.int32)
        self.pair = np.concatenate([np.arange(len(self.edges))] * 2)[order]

    def _components(self, kept: np.ndarray) -> np.ndarray:
        indptr = np.zeros(self.n + 1, dtype=np.int32)
        np.cumsum(np.bincount(self.src[kept], minlength=self.n), out=indptr[1:])
        dst = self.dst[kept]
        graph = csr_matrix((np.ones(len(dst)), dst, indptr), shape=(self.n, self.n))
        return connected_components(graph, directed=False)[1]

    def directions(self, x: np.ndarray, crossed_face: np.ndarray, faces: np.ndarray, max_share: float = 0.25,
                   min_agreement: float = 0.5) -> np.ndarray:
        """Unit direction in which each vertex should move to undo the crossings (zero for
        vertices not on an island). crossed_face (E,): the triangle (row of `faces`) each edge
        crosses, or -1. An island is a part of the cloth cut off by crossing edges from the rest
        of its panel, and no larger than `max_share` of that panel; it moves only where its
        boundary agrees on a direction (the sum of their unit normals at least `min_agreement`
        × their number)."""
        direction = np.zeros((self.n, 3), dtype=np.float32)
        cut = crossed_face >= 0
        # a panel folded through itself is left alone: moving the piece and the layer, both of one
        # fold, apart tore a sleeve folded by the stiff stitches (rand_L3B8Q4G92H: an explosion
        # on the H100, a success without untangling)
        cut[cut] = self.panel[faces[crossed_face[cut], 0]] != self.panel[self.edges[cut, 0]]
        if not cut.any():
            return direction
        part = self._components(~cut[self.pair])
        sizes = np.bincount(part)
        panel_of = np.zeros(len(sizes), dtype=np.int64)
        panel_of[part] = self.panel
        # the main part of each panel: its largest piece after the cut
        by_size = np.argsort(-sizes, kind="stable")
        _, first = np.unique(panel_of[by_size], return_index=True)
        island = sizes <= max_share * self.panel_size[panel_of]
        island[by_size[first]] = False
        if not island.any():
            return direction
        u, v = self.edges[cut, 0], self.edges[cut, 1]
        f = faces[crossed_face[cut]]
        normal = np.cross(x[f[:, 1]] - x[f[:, 0]], x[f[:, 2]] - x[f[:, 0]])
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
        total = np.zeros((len(sizes), 3))
        count = np.zeros(len(sizes))
        into = np.zeros((len(u), 3))
        edge_island = np.full(len(u), -1)  # the island whose boundary each crossing edge is on
        for inside, outside in ((v, u), (u, v)):
            piece = part[inside]
            boundary = (part[outside] != piece) & island[piece]
            # the way into the island through the crossed layer
            way = np.sign(np.einsum("ij,ij->i", x[inside] - x[outside], normal))[:, None] * normal
            np.add.at(total, piece[boundary], way[boundary])
            np.add.at(count, piece[boundary], 1)
            into[boundary] = way[boundary]
            edge_island[boundary] = piece[boundary]
        length = np.linalg.norm(total, axis=1)
        moves = island & (count > 0) & (length >= min_agreement * np.maximum(count, 1))
        back = np.zeros_like(total)
        back[moves] = -total[moves] / length[moves, None]
        on = moves[part]
        direction[on] = back[part[on]]
        # the crossed layer gives way the other way where the island's boundary crosses it (the
        # two surfaces share the correction, as in contour minimization): moving the island
        # alone, the cloth it hangs from pulled it back and it ran out of reach first
        sides = (edge_island >= 0) & moves[edge_island]
        if sides.any():
            give = np.zeros((self.n, 3))
            np.add.at(give, f[sides].reshape(-1), np.repeat(into[sides], 3, axis=0))
            norm = np.linalg.norm(give, axis=1)
            layer = (norm > 0) & ~on
            direction[layer] = give[layer] / norm[layer, None]
        return direction
