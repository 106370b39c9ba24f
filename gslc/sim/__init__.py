"""Cloth simulation: drape a lowered garment (BoxMesh) on a body with stock warp-lang kernels,
on the CPU or on CUDA.

    from gslc.sim import drape, drape_many, mannequin, load_body
    result = drape(mesh, load_body("mean_all.obj"), device="cuda")
    result.success, result.label, result.vertices

Every call returns DrapeResult objects (never raises for a bad garment): `label` is "success"
or one of GarmentCode's failures (`result.LABELS`). See docs/simulation.md.
"""
from __future__ import annotations

import time
from typing import Callable, Iterable, Sequence

import numpy as np

from ..boxmesh import BoxMesh
from .body import Body, MEAN_ALL, load_body, mannequin
from .result import CRASHES, LABELS, SUCCESS, DrapeResult, SimConfig, classify

__all__ = ["Body", "DrapeResult", "LABELS", "MEAN_ALL", "SimConfig", "available_devices", "drape", "drape_many",
           "load_body", "mannequin"]


def _warp():
    import warp as wp

    # no banner, per-module load lines or "no CUDA driver" notice on a CPU-only machine
    wp.config.log_level = max(wp.config.log_level, wp.LOG_ERROR)
    wp.init()
    return wp


def available_devices() -> list[str]:
    """Warp devices here: "cpu" and, with a CUDA driver, "cuda:0", ..."""
    return [str(d) for d in _warp().get_devices()]


def resolve_device(device: str) -> str:
    wp = _warp()
    if device == "cuda" and not wp.is_cuda_available():
        raise ValueError("no CUDA device available")
    try:
        return str(wp.get_device(device))
    except (RuntimeError, ValueError) as e:
        raise ValueError(f"unknown device {device!r}: {e}") from None


def drape(mesh: BoxMesh, body: Body | None = None, config: SimConfig | None = None, device: str = "cpu",
          name: str = "garment", max_frames: int | None = None, progress: Callable | None = None) -> DrapeResult:
    """Drape one garment. `body` defaults to the procedural mannequin."""
    return drape_many([mesh], body, config, device, [name], max_frames=max_frames, progress=progress)[0]


def drape_many(meshes: Sequence[BoxMesh | Exception], body: Body | None = None, config: SimConfig | None = None,
               device: str = "cpu", names: Sequence[str] | None = None, batch_size: int = 1,
               max_frames: int | None = None, progress: Callable | None = None) -> list[DrapeResult]:
    """Drape many garments, `batch_size` of them at a time in one concatenated solve. An entry may
    be an Exception (e.g. from lowering): it comes back as a `crashes` result, like a mesh the
    solver cannot take."""
    from .cloth import build_cloth, validate

    cfg = config or SimConfig()
    body = body or mannequin()
    names = list(names) if names is not None else [f"garment{i}" for i in range(len(meshes))]
    dev = resolve_device(device)
    results: list[DrapeResult | None] = [None] * len(meshes)
    ready = []
    for k, mesh in enumerate(meshes):
        problem = f"{type(mesh).__name__}: {mesh}" if isinstance(mesh, Exception) else validate(mesh)
        if problem is None:
            try:
                ready.append((k, mesh, build_cloth(mesh, cfg.attachment_labels,
                                                    sewing_attachment_labels=cfg.sewing_attachment_labels)))
                continue
            except Exception as e:  # a mesh the constraint builder cannot take: report, don't raise
                problem = f"building constraints: {type(e).__name__}: {e}"
        results[k] = _crashed(names[k], problem, dev, mesh)
    for b in range(0, len(ready), max(1, batch_size)):
        batch = ready[b:b + max(1, batch_size)]
        for k, r in zip([k for k, _, _ in batch], _solve(batch, body, cfg, dev, names, max_frames, progress)):
            results[k] = r
    return results


def _crashed(name, problem, device, mesh=None) -> DrapeResult:
    r = DrapeResult(name, False, CRASHES, [CRASHES], problem, device=device)
    if isinstance(mesh, BoxMesh):
        r.n_vertices, r.n_faces = mesh.n_vertices, mesh.n_faces
    return r


def _solve(batch, body, cfg, device, names, max_frames, progress) -> list[DrapeResult]:
    from .solver import BatchSolver

    try:
        solver = BatchSolver([c for _, _, c in batch], body, cfg, device)
        solver.load()  # kernel compilation / module load: not part of a garment's time
        t0 = time.perf_counter()
        solver.run(max_frames=max_frames, progress=progress)
        measured = solver.measure()
        elapsed = time.perf_counter() - t0
    except Exception as e:  # Warp or solver failure: every garment of the batch crashed
        return [_crashed(names[k], f"simulation: {type(e).__name__}: {e}", device, m) for k, m, _ in batch]
    out = []
    for (k, mesh, cloth), state, m in zip(batch, solver.states, measured):
        r = DrapeResult(names[k], False, SUCCESS, [state.failure] if state.failure else [], state.detail,
                        frames=state.frames, closing_frames=state.closing_frames, release_frame=state.release_frame,
                        static=state.static, time_s=elapsed, device=device, n_vertices=mesh.n_vertices,
                        n_faces=mesh.n_faces, faces=np.asarray(mesh.faces), **m)
        classify(r, cfg, merged=len(cloth.seam_pairs) == 0)
        out.append(r)
    return out
