"""Where a frame goes (issue 24's latency target: median ≤ 3 s a garment alone on an H100; its
throughput target: ≥ 2 garments/s batched). The solver's frame is a captured graph (kernels
launched per substep and per constraint colour) plus host work around it: the cloth BVH refits (one
a garment), the per-frame statistics read back, the phase logic (a garment at a time), and every
`untangle_frames` frames the untangling analysis. This times each part on its own, after the
garments have been draped for --warm frames (so contact is as in a drape), and counts the graph's
kernel launches; with --iterations it also times graphs of other sweep counts, whose difference is
the cost of one sweep, and last the graph with a launch per colour (no grouped tail colours:
solver.grouped_tail), the solver's launch plan before 2026-12-21. Then it launches one frame
without graph capture and tables its activities by kernel (launches, time, share): on CUDA the GPU
time of each kernel, BVH refit kernel, memset and copy (Warp's activity timing); elsewhere the wall
clock of each launch, refit and memset, each run to its end.

    python bench/sim_profile.py --device cuda [--garment rand_07CP4LMJRJ] [--frames 100]
    python bench/sim_profile.py --device cuda --batch 82   # the first 82 garments by name, one solve

With --batch N the first N garments by name (of the shared specs or of --garments) are lowered,
built and solved together as gslc.sim.drape_many solves a batch (a garment it would report as
crashed is left out, and named); --garment is then unused.

Prints two tables: the parts (ms a frame) and the activities of one uncaptured frame."""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import re
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from _data import SHARED, load_garments  # noqa: E402
from sim import lower_all  # noqa: E402


def timed(fn, sync, repeat):
    """Median ms of `fn` over `repeat` calls, each followed by `sync`."""
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        sync()
        out.append((time.perf_counter() - t) * 1e3)
    return statistics.median(out)


@contextlib.contextmanager
def wrapped(owner, attr, around):
    """While open, `owner.attr(*a, **k)` calls `around(real, *a, **k)` (a method gets self in `a`)."""
    real = getattr(owner, attr)
    setattr(owner, attr, lambda *a, **k: around(real, *a, **k))
    try:
        yield
    finally:
        setattr(owner, attr, real)


def solvable_cloths(garments, resolution, cfg):
    """(names, cloths) of the garments drape_many would solve, lowered as bench/sim.py lowers them;
    the others are named on stdout and left out."""
    from gslc.sim import solvable

    meshes, _ = lower_all(garments, resolution)
    names, cloths = [], []
    for (name, _), mesh in zip(garments, meshes):
        cloth, problem = solvable(mesh, cfg)
        if cloth is None:
            print(f"left out {name} (drape_many: crashes): {problem}")
        else:
            names.append(name)
            cloths.append(cloth)
    return names, cloths


def frame_activities(wp, solver, sync):
    """([(name, ms)] of each activity, wall ms) of one frame launched without graph capture, as
    run() has it launched (refits, the frame's launches, the statistics read back). On CUDA each
    kernel's, BVH refit kernel's, memset's and copy's GPU time by Warp's activity timing (whose
    events make the wall clock longer); elsewhere the wall clock of each launch, refit and memset,
    each to its end (the read back is a view there)."""
    def frame():
        solver.refit()
        solver._launch_frame()
        solver.stats.numpy()

    frame()  # first uncaptured launch of each kernel (its launch set-up): not timed
    sync()
    if wp.get_device(solver.device).is_cuda:
        wp.timing_begin(cuda_filter=wp.TIMING_KERNEL | wp.TIMING_KERNEL_BUILTIN | wp.TIMING_MEMCPY | wp.TIMING_MEMSET)
        t = time.perf_counter()
        frame()
        results = wp.timing_end()  # synchronizes
        wall = (time.perf_counter() - t) * 1e3
        # "forward kernel integrate_1a2b3c4d" → "integrate" (Warp calls a kernel whose entry point
        # lacks its "_cuda_kernel_forward" suffix "backward kernel": none runs backward here)
        return [(re.sub(r"^(?:forward|backward) kernel (.*?)(?:_[0-9a-f]{8})?$", r"\1", r.name), r.elapsed)
                for r in results], wall
    out = []

    def timing(label):
        def around(real, *a, **k):
            t = time.perf_counter()
            result = real(*a, **k)
            sync()
            out.append((label(a), (time.perf_counter() - t) * 1e3))
            return result
        return around

    with (wrapped(wp, "launch", timing(lambda a: a[0].key)),
          wrapped(wp.Mesh, "refit", timing(lambda a: "BVH refit (wp.Mesh.refit)")),
          wrapped(wp.array, "zero_", timing(lambda a: "memset (array.zero_)"))):
        t = time.perf_counter()
        frame()
        sync()
        wall = (time.perf_counter() - t) * 1e3
    return out, wall


def print_activities(activities, wall, gpu: bool):
    by_name: dict[str, list] = {}
    for name, ms in activities:
        by_name.setdefault(name, []).append(ms)
    total = sum(ms for _, ms in activities)
    clock = "GPU time (Warp activity timing)" if gpu else "CPU wall clock of each (no CUDA: the GPU table needs CUDA)"
    print(f"\none frame without graph capture: {len(activities)} activities, {total:.2f} ms {clock}; "
          f"the frame's wall clock {wall:.2f} ms\n")
    print("| kernel | launches | total ms | µs a launch | share |\n|---|---|---|---|---|")
    for name, times in sorted(by_name.items(), key=lambda kv: -sum(kv[1])):
        ms = sum(times)
        print(f"| {name} | {len(times)} | {ms:.3f} | {ms / len(times) * 1e3:.1f} | {ms / max(total, 1e-12):.1%} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--garments", nargs="*", default=[], help="GSL documents or folders (default: the shared specs)")
    ap.add_argument("--garment", default="rand_07CP4LMJRJ")
    ap.add_argument("--batch", type=int, default=0, help="profile the first N garments by name in one solve")
    ap.add_argument("--body", default=str(SHARED / "bodies" / "mean_all.obj"))
    ap.add_argument("--segmentation", default=str(SHARED / "bodies" / "ggg_body_segmentation.json"))
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--resolution", type=float, default=1.0)
    ap.add_argument("--warm", type=int, default=60, help="frames draped before timing")
    ap.add_argument("--frames", type=int, default=50, help="repeats of each timed part")
    ap.add_argument("--iterations", default="2,6", help="sweep counts whose whole frame graph is timed too")
    args = ap.parse_args()

    import warp as wp

    from gslc.sim import SimConfig, load_body, resolve_device
    from gslc.sim import solver as S

    device = resolve_device(args.device)
    body = load_body(args.body, segmentation=args.segmentation or None)
    cfg = SimConfig()
    if args.batch:
        garments = sorted(load_garments(args.garments), key=lambda ng: ng[0])[:args.batch]
    else:
        garments = load_garments(args.garments, only=[args.garment])
    names, cloths = solvable_cloths(garments, args.resolution, cfg)
    if not cloths:
        sys.exit("no garment to profile")
    sync = lambda: wp.synchronize_device(device)  # noqa: E731
    n_colours = (max(c.n_fabric_colours for c in cloths)
                 + max(c.n_colours - c.n_fabric_colours for c in cloths))  # as BatchSolver merges them
    print(f"{names[0] if len(names) == 1 else f'{len(names)} garments ({names[0]} … {names[-1]})'}: "
          f"{sum(c.n_vertices for c in cloths)} vertices, {sum(len(c.con_rest) for c in cloths)} constraints "
          f"in {n_colours} colours; device {device} ({wp.get_device(device).name}), warp {wp.__version__}, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    rows = []
    grouping = S.MAX_GROUP
    # the protocol's sweep count always among them: its run times the parts and the activities
    sweeps = sorted({int(k) for k in args.iterations.split(",")} | {cfg.iterations})
    runs = [(k, grouping) for k in sweeps] + [(cfg.iterations, 0)]
    for iterations, S.MAX_GROUP in runs:  # MAX_GROUP 0: a launch per colour (solver.grouped_tail)
        c = dataclasses.replace(cfg, iterations=iterations)
        t = time.perf_counter()
        solver = S.BatchSolver(cloths, body, c, device)
        sync()
        built = (time.perf_counter() - t) * 1e3
        solver.load()
        solver.run(max_frames=args.warm)
        # every garment goes on being timed, a garment that settled within --warm frames too, and
        # at one frame count, so that run(max_frames=that + 1) below is one frame of all of them
        solver.h_active[:] = 1
        solver._upload()
        top = max(s.frames for s in solver.states)
        for s in solver.states:
            s.frames = top
        launches = []
        solver.graph = None
        t = time.perf_counter()
        with wrapped(wp, "launch", lambda real, kernel, *a, **k: (launches.append(kernel.key), real(kernel, *a, **k))[1]):
            solver.frame()  # captures the graph anew, counting its launches
        sync()
        captured = (time.perf_counter() - t) * 1e3
        graph = timed(lambda: wp.capture_launch(solver.graph), sync, args.frames)
        rows.append((f"graph replay, {iterations} sweeps a substep ({len(launches)} launches"
                     f"{'' if S.MAX_GROUP else ', a launch per colour'})", graph, graph / max(len(launches), 1) * 1e3))
        if iterations == cfg.iterations and S.MAX_GROUP:
            def one_frame():
                solver.h_active[:] = 1  # run() ends the garments at their frame limit: go on
                solver._upload()
                solver.run(max_frames=solver.states[0].frames + 1)

            everyone = list(range(len(cloths)))
            # once a solve: drape_many builds a solver (and its graph) at every refill of a batch
            rows.append(("BatchSolver built, once a solve (arrays, launch plan, cloth BVHs)", built, None))
            rows.append(("graph captured and launched, once a solve (its first frame)", captured, None))
            rows.append((f"cloth BVH refits (one a garment: {len(cloths)})", timed(solver.refit, sync, args.frames), None))
            rows.append(("statistics read back (stats.numpy)", timed(lambda: solver.stats.numpy(), sync, args.frames), None))
            rows.append(("whole frame as run() does it (frame + read back + phases)",
                         timed(one_frame, sync, args.frames), None))
            rows.append(("untangling analysis (crossings + islands), every untangle_frames frames",
                         timed(lambda: solver.untangle(everyone), sync, max(3, args.frames // 5)), None))
            solver.h_active[:] = 1
            solver._upload()
            activities = frame_activities(wp, solver, sync)
    print("\n| part | ms | µs a launch |\n|---|---|---|")
    for label, ms, per in rows:
        print(f"| {label} | {ms:.2f} | {'' if per is None else f'{per:.1f}'} |")
    print_activities(*activities, gpu=wp.get_device(device).is_cuda)


if __name__ == "__main__":
    main()
