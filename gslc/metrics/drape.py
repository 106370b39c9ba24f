"""Draping metrics (`gslc eval --sim`): each prediction and its ground truth draped in batches,
draping success overall and conditioned on the ground truth draping, 3D Chamfer; ground-truth
drapes cached by content so that a second evaluation does not drape them again (docs/metrics.md).

A cached drape is named by `drape_key`: the SHA-256 of the garment's canonical GSL text, the body
(vertices, faces, part labels), the lowering resolution, every SimConfig field, the frame limit
and `solver_version()` (the source of the code that lowers and drapes, and the warp-lang version),
so a drape is reused only where the same code would drape the same garment the same way. The
device and the batch size are not in the key: a garment drapes as it would alone whatever the
batch (gslc.sim.drape_many), and the labels do not depend on the device.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from . import chamfer_3d, draping_success
from ..boxmesh import BoxMesh
from ..ir import Garment

NOT_READY = "not_ready"  # the label of a prediction that is not simulator-ready, even after repair
CACHE_FORMAT = 1  # bumped when a cache entry's layout changes
# the code a drape depends on besides its key's data: reading the key's text back into a garment
# (parse, document), lowering (lower, boxmesh, geometry, ir, unionfind) and the solver (sim);
# paths relative to the gslc package
DRAPE_SOURCES = ("parse.py", "document.py", "sim", "lower", "boxmesh.py", "geometry.py", "ir.py", "unionfind.py")
# labels that are not a property of the garment alone: a crash may be the device's (out of
# memory), a timeout the machine's speed; they are draped again next time
UNCACHED_LABELS = ("crashes", "timeout")


def default_cache_dir() -> Path:
    """$XDG_CACHE_HOME/gslc/drapes, or ~/.cache/gslc/drapes."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "gslc" / "drapes"


@functools.lru_cache(maxsize=1)
def solver_version() -> str:
    """A digest of the source files that lower and drape a garment, with the warp-lang and gslc
    versions: any change to the solver or the lowering changes it."""
    import warp

    from .. import __version__

    root = Path(__file__).resolve().parent.parent
    files = []
    for name in DRAPE_SOURCES:
        p = root / name
        files += sorted(p.rglob("*.py")) if p.is_dir() else [p]
    h = hashlib.sha256(f"gslc {__version__} warp {warp.__version__}".encode())
    for f in files:
        h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def body_digest(body) -> str:
    """SHA-256 of what the solver reads of a body: vertices, faces and part labels."""
    h = hashlib.sha256()
    for a in (body.vertices, body.faces, body.face_part if body.face_part is not None else np.zeros(0)):
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode() + a.tobytes())
    h.update(json.dumps(list(body.part_names)).encode())
    return h.hexdigest()


def drape_key(gsl_text: str, body_hash: str, resolution: float, config, max_frames: int | None,
              solver: str | None = None) -> str:
    """The cache name of a garment's drape (see the module docstring)."""
    parts = [f"gslc drape cache {CACHE_FORMAT}", gsl_text, body_hash, repr(float(resolution)),
             json.dumps(asdict(config), sort_keys=True), str(max_frames or config.max_frames),
             solver or solver_version()]
    h = hashlib.sha256()
    for p in parts:  # length-prefixed: no two different part lists make the same byte string
        b = p.encode()
        h.update(len(b).to_bytes(8, "little") + b)
    return h.hexdigest()


class DrapeCache:
    """Drapes on disk, one NPZ per key: the draped BoxMesh (gslc's sidecar layout) and the
    DrapeResult report. Written atomically (gslc.fileio); an unreadable entry is a miss."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)

    def path(self, key: str) -> Path:
        return self.folder / f"{key}.npz"

    def load(self, key: str):
        """(DrapeResult, draped BoxMesh), or None when absent or unreadable."""
        from ..lower.export import read_npz
        from ..sim import DrapeResult

        path = self.path(key)
        try:
            mesh = read_npz(path)
            with np.load(path, allow_pickle=False) as z:
                report = json.loads(str(z["report"]))
        except (OSError, ValueError, KeyError):
            return None
        known = {f.name for f in fields(DrapeResult)}
        r = DrapeResult(**{k: v for k, v in report.items() if k in known})
        r.faces = mesh.faces
        return r, mesh

    def store(self, key: str, result, draped: BoxMesh) -> None:
        """Keep a drape (its `result`, the `draped` mesh); OSError when it cannot be written."""
        from ..fileio import atomic_write_bytes
        from ..lower.export import npz_bytes

        atomic_write_bytes(self.path(key), npz_bytes(draped, report=json.dumps(result.to_dict())))


@dataclass
class PairDrape:
    """How one prediction and its ground truth draped."""

    name: str
    pred: object | None  # DrapeResult; None when the prediction is not simulator-ready
    gt: object  # DrapeResult
    gt_cached: bool  # the ground truth's drape was read from the cache
    chamfer_3d_mm: float | None  # between the two draped surfaces, when both drapes made one

    @property
    def pred_label(self) -> str:
        return self.pred.label if self.pred is not None else NOT_READY

    @property
    def pred_success(self) -> bool:
        return self.pred is not None and self.pred.success

    def row(self) -> dict:
        """The draping fields of this garment's row in `gslc eval`'s output."""
        return {"drape": self.pred_label, "drape_gt": self.gt.label, "drape_gt_cached": self.gt_cached,
                "chamfer_3d_mm": self.chamfer_3d_mm}


def _lowered(garment: Garment, resolution: float):
    """The unmerged BoxMesh of `garment`, or the exception saying why not (drape_many reports it
    as a crash)."""
    from ..lower import lower

    try:
        return lower(garment, resolution, merge=False)
    except ValueError as e:  # LoweringError is one
        return e


def drape_pairs(pairs: Sequence[tuple[str, Garment | None, Garment]], body, config, device: str = "cpu",
                resolution: float = 1.0, max_frames: int | None = None, batch_size: int = 1,
                cache: DrapeCache | None = None,
                on_pair: Callable[[int, PairDrape, BoxMesh | None, BoxMesh | None], None] | None = None,
                on_cache_error: Callable[[OSError], None] | None = None) -> list[PairDrape]:
    """Drape each (name, prediction or None when not ready, ground truth) pair on `body`, all of
    them through one gslc.sim.drape_many run (`batch_size` garments a solve). A ground truth
    found in `cache` is not draped; the others are, once per distinct key, and stored there.
    `on_pair(index, drape, pred mesh, gt mesh)` is called as each pair is complete, with the
    draped BoxMeshes (None where there is none); the draped vertices are released after it.
    A drape that cannot be stored calls `on_cache_error` (else raises OSError)."""
    from ..document import print_gsl
    from ..parse import parse
    from ..sim import drape_many

    body_hash = body_digest(body)
    meshes, names, jobs = [], [], []  # a drape to run: its mesh, its name, and [(pair, side)] it serves
    gt_job: dict[str, int] = {}  # key → index of the drape of that ground truth
    job_key: dict[int, str] = {}
    found: dict[int, tuple] = {}  # pair → (DrapeResult, draped BoxMesh) read from the cache
    for i, (name, pred, gt) in enumerate(pairs):
        if pred is not None:
            meshes.append(_lowered(pred, resolution)); names.append(f"{name} (prediction)"); jobs.append([(i, "pred")])
        text = print_gsl(gt)
        key = drape_key(text, body_hash, resolution, config, max_frames)
        hit = cache.load(key) if cache is not None and key not in gt_job else None
        if hit is not None:
            found[i] = hit
        elif key in gt_job:  # the same ground truth twice: draped once
            jobs[gt_job[key]].append((i, "gt"))
        else:
            gt_job[key] = len(meshes)
            job_key[len(meshes)] = key
            # the garment of the key's text is draped, so that the cached drape is a function of the key
            # (a garment with more digits than the canonical text prints would share a key yet drape apart)
            keyed = parse(text).garment or gt
            meshes.append(_lowered(keyed, resolution)); names.append(f"{name} (ground truth)"); jobs.append([(i, "gt")])
    done: list[dict] = [{} for _ in pairs]  # pair → {side: (DrapeResult, draped BoxMesh or None)}
    waiting = [(pred is not None) + (i not in found) for i, (_, pred, _) in enumerate(pairs)]
    out: list[PairDrape | None] = [None] * len(pairs)

    def complete(i: int):
        (r_pred, m_pred), (r_gt, m_gt) = done[i].get("pred", (None, None)), done[i]["gt"]
        c3 = (chamfer_3d(m_pred.vertices, m_pred.faces, m_gt.vertices, m_gt.faces)
              if m_pred is not None and m_gt is not None else None)
        out[i] = PairDrape(pairs[i][0], r_pred, r_gt, i in found, c3)
        if on_pair is not None:
            on_pair(i, out[i], m_pred, m_gt)
        done[i] = {}  # its draped vertices go

    def finished(j: int, r):
        mesh = meshes[j]
        draped = replace(mesh, vertices=r.vertices) if isinstance(mesh, BoxMesh) and r.vertices is not None else None
        r.vertices = None  # held by `draped` until the pairs it serves are complete
        if j in job_key and cache is not None and draped is not None and r.label not in UNCACHED_LABELS:
            try:
                cache.store(job_key[j], r, draped)
            except OSError as e:
                if on_cache_error is None:
                    raise
                on_cache_error(e)
        for i, side in jobs[j]:
            done[i][side] = (r, draped)
            waiting[i] -= 1
            if waiting[i] == 0:
                complete(i)

    for i, hit in found.items():
        done[i]["gt"] = hit
        if waiting[i] == 0:
            complete(i)
    drape_many(meshes, body, config, device, names, batch_size=batch_size, max_frames=max_frames,
               on_result=finished)
    return out


def drape_summary(drapes: Sequence[PairDrape]) -> dict:
    """Draping success of the predictions over all pairs and conditioned on the ground truth
    draping (the paper's figure is meaningful only where the reference drapes), the ground truths'
    own success, label counts, and 3D Chamfer over the pairs where both drapes succeeded."""
    def rate(part, whole):
        return 100.0 * len(part) / len(whole) if whole else None

    gt_ok = [d for d in drapes if d.gt.success]
    gt_failed = [d for d in drapes if not d.gt.success]
    both = [d for d in gt_ok if d.pred_success]
    c3 = [d.chamfer_3d_mm for d in both if d.chamfer_3d_mm is not None]
    labels = [d.pred_label for d in drapes]
    gt_labels = [d.gt.label for d in drapes]
    return {
        "draping_success": draping_success(labels),
        "draping_success_gt_draped": rate(both, gt_ok),
        "draping_success_gt_failed": rate([d for d in gt_failed if d.pred_success], gt_failed),
        "gt_draping_success": draping_success(gt_labels),
        "draped": sum(d.pred_success for d in drapes),
        "gt_draped": len(gt_ok),
        "draped_where_gt_draped": len(both),
        "chamfer_3d_mm": float(np.mean(c3)) if c3 else None,
        "chamfer_3d_pairs": len(c3),
        "drape_labels": _counts(labels),
        "gt_drape_labels": _counts(gt_labels),
        "gt_drapes_from_cache": sum(d.gt_cached for d in drapes),
    }


def _counts(labels: list[str]) -> dict[str, int]:
    return {lab: labels.count(lab) for lab in sorted(set(labels))}
