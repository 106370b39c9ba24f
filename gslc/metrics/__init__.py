"""Evaluation metrics between a predicted garment and its ground truth (docs/metrics.md).

All metrics work on IR garments (cm, panel-local 2D frames). Panels are compared after
centring each on the centroid of its area; a Hungarian assignment on 1 − IoU pairs the
panels of the two garments.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
import shapely
import shapely.affinity
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from .. import geometry
from ..diagnostics import Diagnostic, DiagnosticError, make
from ..ir import Garment, Panel

PLACEMENT_WEIGHT = 0.05  # tie-break between identical shapes in the panel assignment
SPACING_CM = 0.1  # boundary sampling step (1 mm), for the Chamfer distance and the IoU polygons
# Outlines longer than this are refused (GSL910): 1 km is 7× the shared data's longest garment
# (137 m of outline), 10^6 samples (seconds, a few hundred MB); a 3.6 km panel took 48 s and 2 GB.
MAX_OUTLINE_CM = 100_000.0


@dataclass(frozen=True)
class PanelShape:
    """A panel as the metrics see it: centred outline polygon, boundary samples, edge midpoints."""

    name: str
    polygon: shapely.Polygon  # centred on its area centroid
    samples: np.ndarray  # (m, 2) boundary points every SPACING_CM, centred
    edge_midpoints: np.ndarray  # (n_edges, 2), centred
    offset: np.ndarray  # the centroid that was subtracted (panel-local cm)
    translation: np.ndarray
    rotation: np.ndarray

    @property
    def area(self) -> float:
        return float(self.polygon.area)


def panel_shape(p: Panel) -> PanelShape:
    """Boundary sampled every SPACING_CM along each edge (from its start vertex, so a rotated
    loop origin gives the same points), the polygon through those samples, centred."""
    pts, mids = [], []
    for i, e in enumerate(p.edges):
        p0, p1 = p.edge_endpoints(i)
        n = max(1, int(np.ceil(geometry.length(e, p0, p1) / SPACING_CM)))
        pts.append(geometry.by_arc_length(e, p0, p1, n)[:-1])
        mids.append(geometry.by_arc_length(e, p0, p1, 2)[1])
    boundary = np.concatenate(pts)
    poly = shapely.Polygon(boundary)
    if not poly.is_valid:
        poly = shapely.make_valid(poly).buffer(0)
    c = np.array(poly.centroid.coords[0]) if not poly.is_empty else boundary.mean(axis=0)
    return PanelShape(p.name, shapely.affinity.translate(poly, -c[0], -c[1]), boundary - c,
                      np.array(mids) - c, c, np.asarray(p.placement.translation, float),
                      np.asarray(p.placement.rotation, float))


def iou(a: PanelShape, b: PanelShape) -> float:
    inter = a.polygon.intersection(b.polygon).area
    union = a.polygon.union(b.polygon).area
    return float(inter / union) if union > 0 else 0.0


def _to_ring(points: np.ndarray, ring: np.ndarray, tree: cKDTree) -> np.ndarray:
    """Distance from each point to the closed polyline `ring`: the nearest ring vertex by KD-tree,
    then the exact distance to the two ring segments that meet there."""
    _, k = tree.query(points)
    n = len(ring)
    best = None
    for j0, j1 in ((k - 1) % n, k), (k, (k + 1) % n):
        a, b = ring[j0], ring[j1]
        ab = b - a
        t = np.clip(np.einsum("ij,ij->i", points - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
        d = np.hypot(*(points - (a + t[:, None] * ab)).T)
        best = d if best is None else np.minimum(best, d)
    return best


def chamfer(a: PanelShape, b: PanelShape) -> float:
    """Symmetric mean distance (cm) between the two centred boundaries: the mean over each
    boundary's samples of the distance to the other boundary polyline, averaged both ways."""
    d_ab = _to_ring(a.samples, b.samples, cKDTree(b.samples)).mean()
    d_ba = _to_ring(b.samples, a.samples, cKDTree(a.samples)).mean()
    return float((d_ab + d_ba) / 2)


def unmatched_chamfer(a: PanelShape) -> float:
    """Penalty for a panel with no partner: its boundary's mean distance to its own centroid,
    i.e. its Chamfer distance to a panel shrunk to a point."""
    return float(np.hypot(*a.samples.T).mean())


def match_panels(pred: list[PanelShape], gt: list[PanelShape]) -> list[tuple[int, int]]:
    """Hungarian assignment minimizing Σ (1 − IoU) of the centred panels (IoU on outlines
    simplified to 2 mm, which only the assignment sees), plus PLACEMENT_WEIGHT · min(|Δt| / 1 m, 1):
    garments have identical panels (left/right, front/back twins) that only placement tells apart."""
    if not pred or not gt:
        return []
    coarse_p = [x.polygon.simplify(0.2) for x in pred]
    coarse_g = [x.polygon.simplify(0.2) for x in gt]
    cost = np.ones((len(pred), len(gt)))
    for i, a in enumerate(coarse_p):
        for j, b in enumerate(coarse_g):
            union = a.union(b).area
            if union > 0:
                cost[i, j] = 1.0 - a.intersection(b).area / union
            dt = float(np.linalg.norm(pred[i].translation - gt[j].translation))
            cost[i, j] += PLACEMENT_WEIGHT * min(dt / 100.0, 1.0)
    rows, cols = linear_sum_assignment(cost)
    return list(zip(rows.tolist(), cols.tolist()))


def align_edges(a: PanelShape, b: PanelShape) -> dict[int, int]:
    """Edge index of `a` → edge index of `b`, invariant to the loop origin: the cyclic shift
    (either direction) that brings edge midpoints closest when the edge counts agree, otherwise
    each edge's nearest midpoint."""
    na, nb = len(a.edge_midpoints), len(b.edge_midpoints)
    if na == nb:
        best = None
        for direction in (1, -1):
            for k in range(nb):
                idx = (direction * np.arange(na) + k) % nb
                cost = float(np.hypot(*(a.edge_midpoints - b.edge_midpoints[idx]).T).sum())
                if best is None or cost < best[0]:
                    best = (cost, idx)
        return {i: int(j) for i, j in enumerate(best[1])}
    d = np.linalg.norm(a.edge_midpoints[:, None, :] - b.edge_midpoints[None, :, :], axis=2)
    return {i: int(j) for i, j in enumerate(d.argmin(axis=1))}


@dataclass
class GarmentScores:
    name: str
    pred_panels: int
    gt_panels: int
    matched: int
    chamfer_mm: float  # mean over GT panels and unmatched predicted ones (penalized)
    iou: float  # area-weighted over matched and unmatched panels, %
    iou_garment: float  # Σ intersections / Σ unions, %
    stitch_accuracy: float  # share of GT stitches reproduced, %
    stitch_precision: float
    stitch_recall: float
    stitch_f1: float
    placement_error_mm: float  # mean translation difference of matched panels
    rotation_error_deg: float
    panel_rows: list = field(default_factory=list)

    @property
    def panel_count_correct(self) -> bool:
        return self.pred_panels == self.gt_panels


def outline_length(g: Garment) -> float:
    """Total length (cm) of every panel's outline, curves included."""
    return float(sum(geometry.length(e, *p.edge_endpoints(i)) for p in g.panels for i, e in enumerate(p.edges)))


def size_errors(g: Garment, what: str) -> list[Diagnostic]:
    """GSL910 when the garment's outlines are too long to sample every SPACING_CM (`what` names
    it in the message: "the prediction", "the ground truth")."""
    length = outline_length(g)
    if length <= MAX_OUTLINE_CM:  # False for NaN too
        return []
    return [make("GSL910", f"{what}'s panel outlines total {length / 100:.4g} m (limit {MAX_OUTLINE_CM / 100:g} m): "
                           f"sampled every {SPACING_CM * 10:g} mm they would be {length / SPACING_CM:.3g} points",
                 help="a coordinate or a curve parameter is off by orders of magnitude; `gslc lint` says which")]


def evaluate(pred: Garment, gt: Garment, name: str = "") -> GarmentScores:
    """The 2D scores of `pred` against `gt`. Raises DiagnosticError (GSL910), before sampling
    anything, when either garment's outlines are too long to sample."""
    too_large = size_errors(gt, "the ground truth") + size_errors(pred, "the prediction")
    if too_large:
        raise DiagnosticError(too_large)
    ps = [panel_shape(p) for p in pred.panels]
    gs = [panel_shape(p) for p in gt.panels]
    pairs = match_panels(ps, gs)
    matched_p = {i for i, _ in pairs}
    matched_g = {j for _, j in pairs}
    chamfers, ious, weights, rows = [], [], [], []
    inter_sum = union_sum = 0.0
    place, rot = [], []
    for i, j in pairs:
        a, b = ps[i], gs[j]
        c, u = chamfer(a, b), iou(a, b)
        chamfers.append(c)
        ious.append(u)
        weights.append(b.area)
        inter = a.polygon.intersection(b.polygon).area
        inter_sum += inter
        union_sum += a.area + b.area - inter
        place.append(float(np.linalg.norm(a.translation - b.translation)))
        rot.append(float(np.abs((a.rotation - b.rotation + 180) % 360 - 180).max()))
        rows.append({"pred": a.name, "gt": b.name, "chamfer_mm": c * 10, "iou": u * 100})
    for j, b in enumerate(gs):
        if j not in matched_g:
            chamfers.append(unmatched_chamfer(b)); ious.append(0.0); weights.append(b.area)
            union_sum += b.area
            rows.append({"pred": None, "gt": b.name, "chamfer_mm": unmatched_chamfer(b) * 10, "iou": 0.0})
    for i, a in enumerate(ps):
        if i not in matched_p:
            chamfers.append(unmatched_chamfer(a)); ious.append(0.0); weights.append(a.area)
            union_sum += a.area
            rows.append({"pred": a.name, "gt": None, "chamfer_mm": unmatched_chamfer(a) * 10, "iou": 0.0})
    w = np.asarray(weights)
    iou_w = float(np.dot(w, ious) / w.sum()) if w.sum() > 0 else 0.0
    acc, prec, rec, f1 = stitch_scores(pred, gt, ps, gs, pairs)
    return GarmentScores(
        name, len(ps), len(gs), len(pairs), float(np.mean(chamfers)) * 10 if chamfers else 0.0,
        iou_w * 100, (inter_sum / union_sum * 100) if union_sum > 0 else 0.0, acc, prec, rec, f1,
        float(np.mean(place)) * 10 if place else 0.0, float(np.mean(rot)) if rot else 0.0, rows)


def stitch_scores(pred: Garment, gt: Garment, ps, gs, pairs) -> tuple[float, float, float, float]:
    """Accuracy (= recall), precision, recall and F1 in %, of stitches as unordered pairs of GT
    edges after mapping predicted (panel, edge) through the matching and edge alignment."""
    panel_map = {ps[i].name: (gs[j].name, align_edges(ps[i], gs[j])) for i, j in pairs}

    def key(s, mapping):
        ends = []
        for r in (s.a, s.b):
            if mapping is None:
                ends.append((r.panel, r.edge))
            elif r.panel in mapping and r.edge in mapping[r.panel][1]:
                ends.append((mapping[r.panel][0], mapping[r.panel][1][r.edge]))
            else:
                return None
        return frozenset(ends)

    gt_set = {key(s, None) for s in gt.stitches}
    pred_set = {k for k in (key(s, panel_map) for s in pred.stitches) if k is not None}
    hit = len(gt_set & pred_set)
    rec = hit / len(gt_set) * 100 if gt_set else 100.0
    prec = hit / len(pred.stitches) * 100 if pred.stitches else (100.0 if not gt_set else 0.0)
    f1 = 2 * prec * rec / (prec + rec) if prec + rec > 0 else 0.0
    return rec, prec, rec, f1


@dataclass
class Summary:
    garments: int
    chamfer_mm: float
    iou: float
    iou_garment: float
    stitch_accuracy: float
    stitch_precision: float
    stitch_recall: float
    stitch_f1: float
    panel_count_accuracy: float
    placement_error_mm: float
    rotation_error_deg: float


def summarize(scores: list[GarmentScores]) -> Summary:
    def mean(attr):
        return float(np.mean([getattr(s, attr) for s in scores])) if scores else 0.0

    return Summary(len(scores), mean("chamfer_mm"), mean("iou"), mean("iou_garment"), mean("stitch_accuracy"),
                   mean("stitch_precision"), mean("stitch_recall"), mean("stitch_f1"),
                   float(np.mean([s.panel_count_correct for s in scores]) * 100) if scores else 0.0,
                   mean("placement_error_mm"), mean("rotation_error_deg"))


def as_dict(x) -> dict:
    d = asdict(x)
    d.pop("panel_rows", None)
    return d


def chamfer_3d(vertices_a, faces_a, vertices_b, faces_b, samples: int = 20000, seed: int = 0) -> float:
    """3D Chamfer distance (mm) between two surfaces (cm): `samples` points drawn on each surface
    uniformly by area (trimesh, seeded), symmetric mean of nearest-neighbour distances."""
    import trimesh

    def draw(v, f):
        mesh = trimesh.Trimesh(np.asarray(v, float), np.asarray(f), process=False)
        pts, _ = trimesh.sample.sample_surface(mesh, samples, seed=seed)
        return pts

    pa, pb = draw(vertices_a, faces_a), draw(vertices_b, faces_b)
    d_ab = cKDTree(pb).query(pa)[0].mean()
    d_ba = cKDTree(pa).query(pb)[0].mean()
    return float((d_ab + d_ba) / 2 * 10)


def draping_success(labels: list[str | None]) -> float:
    """Share (%) of simulations that ended without a failure label (None or "success")."""
    if not labels:
        return 0.0
    return float(np.mean([lab in (None, "success") for lab in labels]) * 100)
