"""From a BoxMesh to the solver's constraint set (NumPy, and one Warp CPU kernel for the colouring).

Every internal constraint is a two-vertex distance constraint:
- stretch: each mesh edge, rest length from the 2D pattern (`face_rest`), so a welded seam vertex
  shared by two panels keeps both panels' flat lengths;
- bend: the two vertices opposite each interior edge, rest distance of the two triangles unfolded
  flat (cloth is flat at rest);
- stitch: each unmerged `seam_pairs` pair, rest length 0.
Constraints are graph-coloured (no two in one colour share a vertex) so each colour is one
race-free kernel launch; several garments are concatenated colour by colour into one solve.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from ..boxmesh import BoxMesh

STRETCH, BEND, STITCH = 0, 1, 2


@dataclass(frozen=True, eq=False)
class Cloth:
    positions: np.ndarray  # (V, 3) float64 cm
    faces: np.ndarray  # (F, 3) int64
    inv_mass: np.ndarray  # (V,) float64, normalized to a mean mass of 1
    edges: np.ndarray  # (E, 2) mesh edges
    edge_rest: np.ndarray  # (E,) cm
    con_ij: np.ndarray  # (C, 2) constraint vertices, sorted by colour
    con_rest: np.ndarray  # (C,)
    con_kind: np.ndarray  # (C,) STRETCH / BEND / STITCH
    colour_offsets: np.ndarray  # (n_colours + 1,) constraint index where each colour starts
    seam_pairs: np.ndarray  # (K, 2)
    partner_offsets: np.ndarray  # (V + 1,) CSR: each vertex's seam neighbourhood (see _seam_neighbourhood)
    partners: np.ndarray
    attached: np.ndarray  # (V,) int: 1 held at its height while attachments are on, 2 also while sewing
    uv: np.ndarray  # (V, 2) pattern position, cm
    panel: np.ndarray  # (V,) panel index
    area: float  # cm², from the 2D pattern
    through_arms: np.ndarray  # (V,) bool: not on a sleeve or cuff panel (passes through the arms while sewing)
    placed_overlaps: np.ndarray  # (P, P) bool: panels lying on each other as placed (see _placed_overlaps)

    @property
    def n_vertices(self) -> int:
        return len(self.positions)

    @property
    def n_colours(self) -> int:
        return len(self.colour_offsets) - 1

    @property
    def n_fabric_colours(self) -> int:
        """Colours of stretch and bend constraints; the stitch colours follow them."""
        return int(np.count_nonzero(self.con_kind[self.colour_offsets[:-1]] != STITCH))


def validate(mesh: BoxMesh) -> str | None:
    """Why this BoxMesh cannot be simulated, or None."""
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) < 3:
        return f"no vertices (shape {v.shape})"
    if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        return f"no triangles (shape {f.shape})"
    if f.min() < 0 or f.max() >= len(v):
        return "face indices out of range"
    if not np.isfinite(v).all() or not np.isfinite(mesh.face_rest).all():
        return "non-finite vertex positions"
    if np.asarray(mesh.face_rest).shape != (len(f), 3, 2):
        return f"face_rest has shape {np.asarray(mesh.face_rest).shape}, expected {(len(f), 3, 2)}"
    sp = np.asarray(mesh.seam_pairs).reshape(-1, 2)
    if len(sp) and (sp.min() < 0 or sp.max() >= len(v)):
        return "seam pair indices out of range"
    return None


def _unique_pairs(pairs: np.ndarray, n: int, return_inverse: bool = False):
    """np.unique(pairs, axis=0) for vertex pairs below n, through one int64 key a·n + b (the same
    lexicographic order; ~10× faster than sorting rows)."""
    key = pairs[:, 0].astype(np.int64) * n + pairs[:, 1]
    out = np.unique(key, return_inverse=return_inverse)
    keys = out[0] if return_inverse else out
    unique = np.stack([keys // n, keys % n], axis=1)
    return (unique, out[1]) if return_inverse else unique


def _rest_lengths(face_rest: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unique mesh edges, their rest lengths (mean over the faces that hold them), and for each
    face-corner edge (F, 3: edge k runs from corner k to k+1) its index into the unique edges."""
    corner_edges = np.stack([faces, np.roll(faces, -1, axis=1)], axis=-1)  # (F, 3, 2)
    lens = np.linalg.norm(face_rest - np.roll(face_rest, -1, axis=1), axis=-1)  # (F, 3)
    key = np.sort(corner_edges.reshape(-1, 2), axis=1)
    edges, inverse = _unique_pairs(key, int(faces.max()) + 1 if faces.size else 1, return_inverse=True)
    inverse = inverse.reshape(-1)
    rest = np.bincount(inverse, weights=lens.reshape(-1), minlength=len(edges)) / np.bincount(inverse, minlength=len(edges))
    return edges, rest, inverse.reshape(faces.shape)


def _bending_pairs(faces: np.ndarray, face_rest: np.ndarray, corner_edge: np.ndarray, n_edges: int):
    """(B, 2) vertex pairs opposite each edge with exactly two faces, and their flat distance."""
    f_idx = np.repeat(np.arange(len(faces)), 3)
    k_idx = np.tile(np.arange(3), len(faces))
    e = corner_edge.reshape(-1)
    count = np.bincount(e, minlength=n_edges)
    keep = count[e] == 2
    e, f_idx, k_idx = e[keep], f_idx[keep], k_idx[keep]
    order = np.argsort(e, kind="stable")
    e, f_idx, k_idx = e[order], f_idx[order], k_idx[order]
    f1, k1, f2, k2 = f_idx[0::2], k_idx[0::2], f_idx[1::2], k_idx[1::2]
    opp1, opp2 = (k1 + 2) % 3, (k2 + 2) % 3
    c, d = faces[f1, opp1], faces[f2, opp2]
    # triangle 1 in its 2D frame: edge from corner k1 (a) to k1+1 (b), apex c
    a1, b1, c1 = face_rest[f1, k1], face_rest[f1, (k1 + 1) % 3], face_rest[f1, opp1]
    # triangle 2 holds the same edge reversed (b → a) if consistently oriented
    same_dir = faces[f2, k2] == faces[f1, k1]
    a2 = np.where(same_dir[:, None], face_rest[f2, k2], face_rest[f2, (k2 + 1) % 3])
    b2 = np.where(same_dir[:, None], face_rest[f2, (k2 + 1) % 3], face_rest[f2, k2])
    d2 = face_rest[f2, opp2]
    length = np.linalg.norm(b1 - a1, axis=1)
    ok = length > 1e-9

    def apex(a, b, p):  # coordinates of p along ab and (unsigned) off it
        u = b - a
        ln = np.linalg.norm(u, axis=1, keepdims=True)
        ln = np.where(ln > 1e-12, ln, 1.0)
        u = u / ln
        q = p - a
        along = (q * u).sum(1)
        off = np.abs(q[:, 0] * u[:, 1] - q[:, 1] * u[:, 0])
        return along, off

    s1, h1 = apex(a1, b1, c1)
    s2, h2 = apex(a2, b2, d2)
    rest = np.hypot(s1 - s2, h1 + h2)  # unfolded flat: apexes on opposite sides of the edge
    ok &= c != d
    return np.stack([c, d], 1)[ok], rest[ok]


def _compose(r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """Pairs (a, c) with (a, b) in r1 and (b, c) in r2 (relations as (n, 2) arrays)."""
    r2 = r2[np.argsort(r2[:, 0], kind="stable")]
    lo = np.searchsorted(r2[:, 0], r1[:, 1], side="left")
    hi = np.searchsorted(r2[:, 0], r1[:, 1], side="right")
    count = hi - lo
    a = np.repeat(r1[:, 0], count)
    start = np.repeat(lo - np.cumsum(np.r_[0, count[:-1]]), count)
    c = r2[np.arange(count.sum()) + start, 1]
    return np.stack([a, c], axis=1)


def _seam_neighbourhood(seam: np.ndarray, edges: np.ndarray, nv: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR lists of the vertices whose triangles never collide with vertex i: the vertices within
    two mesh edges of i across a seam, R(i) ∪ N(R(i)) ∪ R(N(i)) with R = P ∪ N∘P ∪ P∘N (P: seam
    partners, N: mesh neighbours). Across a closed seam those triangles touch i by construction;
    repelling them would wedge the seam open. One edge was not enough: where a seam folds, the
    first row of cloth on one side rests on the second row of the other and pushes it every
    substep (seen on shirt_mean's centre-front seam, swaying 1 cm sideways to frame 2,400; the
    tiered skirt rand_4D6RUPW2W5 swung to frame 2,400 and settles by 207 with two edges). The
    same-panel filter likewise leaves out cloth within 3 mean edges (collect_self_candidates)."""
    if len(seam) == 0:
        return np.zeros(nv + 1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    p = np.concatenate([seam, seam[:, ::-1]])
    a = np.concatenate([edges, edges[:, ::-1]])
    rel = _unique_pairs(np.concatenate([p, _compose(p, a), _compose(a, p)]), nv)
    rel = np.concatenate([rel, _compose(rel, a), _compose(a, rel)])
    rel = _unique_pairs(rel[rel[:, 0] != rel[:, 1]], nv)  # sorted by vertex, then neighbour
    return np.searchsorted(rel[:, 0], np.arange(nv + 1)).astype(np.int64), rel[:, 1].astype(np.int64)


@wp.kernel
def _greedy_colours(ij: wp.array2d[wp.int64], used: wp.array2d[wp.int8], colour: wp.array[wp.int64]):
    """One thread: the constraints in index order, each taking the smallest colour not yet taken
    at either of its vertices."""
    for k in range(ij.shape[0]):
        i = int(ij[k, 0])
        j = int(ij[k, 1])
        c = int(0)
        while used[i, c] != wp.int8(0) or used[j, c] != wp.int8(0):
            c += 1
        colour[k] = wp.int64(c)
        used[i, c] = wp.int8(1)
        used[j, c] = wp.int8(1)


def colour_constraints(ij: np.ndarray, n_vertices: int) -> np.ndarray:
    """Greedy colouring of two-vertex constraints in index order: a colour per constraint, the
    smallest one that no earlier constraint at either of its vertices took, so no two constraints
    of one colour share a vertex. Sequential by nature, so one CPU thread of compiled Warp (NumPy
    rounds of the same greedy took 5 s for a 62k-vertex garment)."""
    n = len(ij)
    if n == 0:
        return np.full(0, -1, dtype=np.int64)
    degree = np.bincount(np.asarray(ij).reshape(-1), minlength=n_vertices)
    width = 2 * int(degree.max())  # a constraint meets at most 2 (degree - 1) others
    colour = wp.empty(n, dtype=wp.int64, device="cpu")
    wp.launch(_greedy_colours, 1, [wp.array(np.ascontiguousarray(ij, dtype=np.int64), dtype=wp.int64, device="cpu"),
                                   wp.zeros((n_vertices, width), dtype=wp.int8, device="cpu"), colour], device="cpu")
    return colour.numpy()


def build_cloth(mesh: BoxMesh, attachment_labels: tuple[str, ...] = (), density: float = 1.0,
                sewing_attachment_labels: tuple[str, ...] = ()) -> Cloth:
    faces = np.asarray(mesh.faces, dtype=np.int64)
    face_rest = np.asarray(mesh.face_rest, dtype=np.float64)
    positions = np.asarray(mesh.vertices, dtype=np.float64)
    nv = len(positions)
    edges, edge_rest, corner_edge = _rest_lengths(face_rest, faces)
    bend_ij, bend_rest = _bending_pairs(faces, face_rest, corner_edge, len(edges))
    seam = np.asarray(mesh.seam_pairs, dtype=np.int64).reshape(-1, 2)
    seam = seam[seam[:, 0] != seam[:, 1]]
    seam = _unique_pairs(np.sort(seam, axis=1), nv)

    # vertex masses: a third of each adjacent triangle's flat area (any density: only ratios matter)
    r = face_rest
    tri_area = 0.5 * np.abs((r[:, 1, 0] - r[:, 0, 0]) * (r[:, 2, 1] - r[:, 0, 1])
                            - (r[:, 2, 0] - r[:, 0, 0]) * (r[:, 1, 1] - r[:, 0, 1]))
    mass = np.bincount(faces.reshape(-1), weights=np.repeat(tri_area / 3.0, 3), minlength=nv) * density
    used = mass > 0
    mean_mass = mass[used].mean() if used.any() else 1.0
    inv_mass = np.where(used, mean_mass / np.where(used, mass, 1.0), 0.0)

    ij = np.concatenate([edges, bend_ij, seam])
    rest = np.concatenate([edge_rest, bend_rest, np.zeros(len(seam))])
    kind = np.concatenate([np.full(len(edges), STRETCH), np.full(len(bend_ij), BEND), np.full(len(seam), STITCH)])
    # stitches get colours of their own, solved last in each sweep: a sweep always ends with the
    # seams closed and the fabric (slightly compliant) takes up what does not fit
    fabric = colour_constraints(ij[:len(edges) + len(bend_ij)], nv)
    n_fabric = int(fabric.max()) + 1 if len(fabric) else 0
    colour = np.concatenate([fabric, colour_constraints(seam, nv) + n_fabric])
    order = np.argsort(colour, kind="stable")
    n_colours = int(colour.max()) + 1 if len(colour) else 0
    offsets = np.searchsorted(colour[order], np.arange(n_colours + 1))

    partner_offsets, partners = _seam_neighbourhood(seam, edges, nv)

    attached = np.zeros(nv, dtype=np.int64)
    for label in attachment_labels:
        attached[mesh.label_mask(label)] = 2 if label in sewing_attachment_labels else 1
    return Cloth(positions, faces, inv_mass, edges, edge_rest, ij[order], rest[order], kind[order], offsets,
                 seam, partner_offsets, partners, attached, np.asarray(mesh.uv, dtype=np.float64),
                 np.asarray(mesh.vertex_panel, dtype=np.int64), float(tri_area.sum()),
                 _through_arms(mesh), _placed_overlaps(mesh, seam, float(np.mean(edge_rest)) if len(edge_rest) else 1.0))


def _placed_overlaps(mesh: BoxMesh, seam: np.ndarray, mean_edge: float, min_pairs: int = 3) -> np.ndarray:
    """Pairs of panels placed on top of each other: at least `min_pairs` vertices of one within a
    quarter of a mean edge of a vertex of the other, seam vertices left out (seams may be placed
    closed). GarmentCode places some layers in one plane (a skirt's tiers on the skirt, flared
    trouser cuffs on each other, long sleeves' cuffs on a skirt at hip height): which side of the
    other each vertex takes is then rounding noise, and self contact keeps whatever it took
    (rand_UIU5CN59AW: 14,334 crossing edges after one frame at 1 cm, none as placed)."""
    from scipy.spatial import cKDTree

    n_panels = len(mesh.panel_names)
    x = np.asarray(mesh.vertices, dtype=np.float64)
    panel = np.asarray(mesh.vertex_panel, dtype=np.int64)
    free = np.ones(len(x), dtype=bool)
    free[seam.reshape(-1)] = False
    idx = np.flatnonzero(free)
    pairs = cKDTree(x[idx]).query_pairs(0.25 * mean_edge, output_type="ndarray")
    a, b = panel[idx[pairs[:, 0]]], panel[idx[pairs[:, 1]]]
    other = a != b
    counts = np.zeros((n_panels, n_panels), dtype=np.int64)
    np.add.at(counts, (a[other], b[other]), 1)
    return counts + counts.T >= min_pairs


ARM_PANEL_WORDS = ("sleeve", "cuff")  # panels that wrap an arm (GarmentCode's names: left_sleeve_f, sl_left_cuff_b)


def _through_arms(mesh: BoxMesh) -> np.ndarray:
    """Vertices of panels that do not wrap an arm (one labelled `arm`, or without a label, one
    named like a sleeve or cuff): a torso panel placed flat in front of the body reaches past the
    A-pose arms, and its side seams must close between arm and torso."""
    labels = mesh.panel_labels or ("",) * len(mesh.panel_names)
    arm_panel = np.array([label == "arm" or (not label and any(w in name.lower() for w in ARM_PANEL_WORDS))
                          for name, label in zip(mesh.panel_names, labels)] + [False])
    return ~arm_panel[np.asarray(mesh.vertex_panel, dtype=np.int64)]
