"""Where one garment's frame goes (issue 24's latency target: median ≤ 3 s a garment alone on an
H100). The solver's frame is a captured graph (kernels launched per substep and per constraint
colour) plus host work around it: the cloth BVH refit, the per-frame statistics read back, the
phase logic, and every `untangle_frames` frames the untangling analysis. This times each part on
its own, after the garment has been draped for --warm frames (so contact is as in a drape), and
counts the graph's kernel launches; with --iterations it also times graphs of other sweep counts,
whose difference is the cost of one sweep, and last the graph with a launch per colour (no grouped
tail colours: solver.grouped_tail), the solver's launch plan before 2026-12-21.

    python bench/sim_profile.py --device cuda [--garment rand_07CP4LMJRJ] [--frames 100]

Prints one table (ms a frame)."""
from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from _data import SHARED, load_garments  # noqa: E402


def timed(fn, sync, repeat):
    """Median ms of `fn` over `repeat` calls, each followed by `sync`."""
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        sync()
        out.append((time.perf_counter() - t) * 1e3)
    return statistics.median(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--garments", nargs="*", default=[], help="GSL documents or folders (default: the shared specs)")
    ap.add_argument("--garment", default="rand_07CP4LMJRJ")
    ap.add_argument("--body", default=str(SHARED / "bodies" / "mean_all.obj"))
    ap.add_argument("--segmentation", default=str(SHARED / "bodies" / "ggg_body_segmentation.json"))
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--resolution", type=float, default=1.0)
    ap.add_argument("--warm", type=int, default=60, help="frames draped before timing")
    ap.add_argument("--frames", type=int, default=50, help="repeats of each timed part")
    ap.add_argument("--iterations", default="2,6", help="sweep counts whose whole frame graph is timed too")
    args = ap.parse_args()

    import warp as wp

    from gslc.lower import lower
    from gslc.sim import SimConfig, load_body, resolve_device
    from gslc.sim import solver as S
    from gslc.sim.cloth import build_cloth

    device = resolve_device(args.device)
    body = load_body(args.body, segmentation=args.segmentation or None)
    [(name, garment)] = load_garments(args.garments, only=[args.garment])
    mesh = lower(garment, resolution=args.resolution, merge=False)
    cfg = SimConfig()
    cloth = build_cloth(mesh, cfg.attachment_labels, sewing_attachment_labels=cfg.sewing_attachment_labels)
    sync = lambda: wp.synchronize_device(device)  # noqa: E731
    print(f"{name}: {cloth.n_vertices} vertices, {len(cloth.con_rest)} constraints in {cloth.n_colours} colours; "
          f"device {device} ({wp.get_device(device).name}), warp {wp.__version__}, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    rows = []
    grouping = S.MAX_GROUP
    runs = [(int(k), grouping) for k in args.iterations.split(",")] + [(cfg.iterations, 0)]
    for iterations, S.MAX_GROUP in runs:  # MAX_GROUP 0: a launch per colour (solver.grouped_tail)
        c = dataclasses.replace(cfg, iterations=iterations)
        solver = S.BatchSolver([cloth], body, c, device)
        solver.load()
        solver.run(max_frames=args.warm)
        solver.h_active[:] = 1  # a garment that settled within --warm frames goes on being timed
        solver._upload()
        launches = []
        real_launch = wp.launch
        S.wp.launch = lambda kernel, *a, **k: (launches.append(kernel.key), real_launch(kernel, *a, **k))[1]
        solver.graph = None
        solver.frame()  # captures the graph anew, counting its launches
        S.wp.launch = real_launch
        sync()
        graph = timed(lambda: wp.capture_launch(solver.graph), sync, args.frames)
        rows.append((f"graph replay, {iterations} sweeps a substep ({len(launches)} launches"
                     f"{'' if S.MAX_GROUP else ', a launch per colour'})", graph, graph / max(len(launches), 1) * 1e3))
        if iterations == cfg.iterations and S.MAX_GROUP:
            def one_frame():
                solver.h_active[:] = 1  # run() ends the garment at its frame limit: go on
                solver._upload()
                solver.run(max_frames=solver.states[0].frames + 1)

            rows.append(("cloth BVH refit", timed(solver.refit, sync, args.frames), None))
            rows.append(("statistics read back (stats.numpy)", timed(lambda: solver.stats.numpy(), sync, args.frames), None))
            rows.append(("whole frame as run() does it (frame + read back + phases)",
                         timed(one_frame, sync, args.frames), None))
            rows.append(("untangling analysis (crossings + islands), every untangle_frames frames",
                         timed(lambda: solver.untangle([0]), sync, max(3, args.frames // 5)), None))
    print("\n| part | ms | µs a launch |\n|---|---|---|")
    for label, ms, per in rows:
        print(f"| {label} | {ms:.2f} | {'' if per is None else f'{per:.1f}'} |")


if __name__ == "__main__":
    main()
