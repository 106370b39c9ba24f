"""Cloth simulation: drape a lowered garment (BoxMesh) on a body with stock warp-lang kernels,
on the CPU or on CUDA.

    from gslc.sim import drape, drape_many, mannequin, load_body
    result = drape(mesh, load_body("mean_all.obj"), device="cuda")
    result.success, result.label, result.vertices

Every call returns DrapeResult objects (never raises for a bad garment): `label` is "success"
or one of GarmentCode's failures (`result.LABELS`). See docs/simulation.md.
"""
from __future__ import annotations

import collections
from typing import Callable, Iterable, Sequence

import numpy as np

from ..boxmesh import BoxMesh
from .body import ARMS, Body, MEAN_ALL, load_body, mannequin
from .result import CRASHES, LABELS, SUCCESS, DrapeResult, SimConfig, classify

__all__ = ["ARMS", "Body", "DrapeResult", "LABELS", "MEAN_ALL", "SimConfig", "available_devices", "drape", "drape_many",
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
               max_frames: int | None = None, progress: Callable | None = None,
               on_result: Callable[[int, DrapeResult], None] | None = None) -> list[DrapeResult]:
    """Drape many garments, up to `batch_size` of them at a time in one concatenated solve. When
    half of a solve's garments are done, the unfinished ones move on to a new solve, with waiting
    garments filling the freed places, or alone once none wait: a garment that runs to the last
    frame does not hold a whole batch's worth of the device (its arrays, its BVH refits) to
    itself. Each garment drapes as it would alone
    (on the CPU bit for bit; see BatchSolver.take). An entry may be an Exception (e.g. from
    lowering): it comes back as a `crashes` result, like a mesh the solver cannot take.
    `time_s` of a batched garment is the wall clock from its first solve to its end.
    `on_result(index, result)` is called as each garment finishes (in the order they finish), so a
    caller can write outputs as they come."""
    cfg = config or SimConfig()
    body = body or mannequin()
    names = list(names) if names is not None else [f"garment{i}" for i in range(len(meshes))]
    dev = resolve_device(device)
    results: list[DrapeResult | None] = [None] * len(meshes)

    def deliver(k: int, r: DrapeResult):
        results[k] = r
        if on_result is not None:
            on_result(k, r)

    waiting = collections.deque()
    for k, mesh in enumerate(meshes):
        cloth, problem = solvable(mesh, cfg)
        if cloth is None:
            deliver(k, _crashed(names[k], problem, dev, mesh))
        else:
            waiting.append((k, mesh, cloth, None))
    batch_size = max(1, batch_size)
    running = []  # (index, mesh, cloth, Carried or None)
    while waiting or running:
        while waiting and len(running) < batch_size:
            running.append(waiting.popleft())
        running = _solve(running, body, cfg, dev, names, max_frames, progress, deliver,
                         until_active=len(running) // 2)
    return results


def solvable(mesh: BoxMesh | Exception, cfg: SimConfig):
    """(its Cloth, None) for a mesh the solver can take, else (None, why): what drape_many
    reports as `crashes` (an Exception in place of the mesh, e.g. from lowering, is one)."""
    from .cloth import build_cloth, validate

    problem = f"{type(mesh).__name__}: {mesh}" if isinstance(mesh, Exception) else validate(mesh)
    if problem is not None:
        return None, problem
    try:
        return build_cloth(mesh, cfg.attachment_labels, sewing_attachment_labels=cfg.sewing_attachment_labels), None
    except Exception as e:  # a mesh the constraint builder cannot take: report, don't raise
        return None, f"building constraints: {type(e).__name__}: {e}"


def _crashed(name, problem, device, mesh=None) -> DrapeResult:
    r = DrapeResult(name, False, CRASHES, [CRASHES], problem, device=device)
    if isinstance(mesh, BoxMesh):
        r.n_vertices, r.n_faces = mesh.n_vertices, mesh.n_faces
    return r


def _solve(running, body, cfg, device, names, max_frames, progress, deliver, until_active):
    """One solve of the `running` garments until at most `until_active` go on; the finished ones'
    results go to `deliver(index, result)`, the unfinished ones come back (with their state) to go on."""
    from .solver import BatchSolver

    try:
        solver = BatchSolver([c for _, _, c, _ in running], body, cfg, device, [carry for *_, carry in running])
        solver.load()  # kernel compilation / module load: not part of a garment's time
        solver.run(max_frames=max_frames, progress=progress, until_active=until_active)
        done = [g for g in range(len(running)) if not solver.h_active[g]]
        measured = solver.measure(done)
    except Exception as e:  # Warp or solver failure: every garment of the solve crashed
        for k, m, _, _ in running:
            deliver(k, _crashed(names[k], f"simulation: {type(e).__name__}: {e}", device, m))
        return []
    for g, m in zip(done, measured):
        k, mesh, cloth, _ = running[g]
        state = solver.states[g]
        r = DrapeResult(names[k], False, SUCCESS, [state.failure] if state.failure else [], state.detail,
                        frames=state.frames, closing_frames=state.closing_frames, release_frame=state.release_frame,
                        static=state.static, time_s=state.time_s, device=device, n_vertices=mesh.n_vertices,
                        n_faces=mesh.n_faces, faces=np.asarray(mesh.faces), **m)
        classify(r, cfg, merged=len(cloth.seam_pairs) == 0)
        deliver(k, r)
    going = [g for g in range(len(running)) if solver.h_active[g]]
    return [(*running[g][:3], carry) for g, carry in zip(going, solver.take(going))]
