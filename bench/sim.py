"""Drape benchmark: the full protocol (60 fps, 10 substeps, ≤ 2400 frames, early static stop) on
GarmentCode's mean_all body, one garment at a time (per-garment latency) and/or several garments
per solve (throughput). Prints one row per garment and a summary table (success rate, failure
labels, median / p90 seconds per garment, garments per second).

    python bench/sim.py --device cuda                       # the 164 shared specs, sequential
    python bench/sim.py --device cuda --batch 82 --mode batched   # up to 82 garments per solve
    python bench/sim.py --device cpu --limit 4 --resolution 2   # a small CPU subset
    python bench/sim.py --device cuda --mode batched --batch 28 --failures-of pass.json --set iterations=8

Inputs: the shared GarmentCode specs (../shared/data/garmentcode, encoded in memory) or, with
--garments, GSL documents (files or folders). Body: --body (default the shared mean_all.obj)."""
from __future__ import annotations

import argparse
import collections
import json
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from _data import SHARED, load_garments  # noqa: E402 (after the path set-up)


def lower_all(garments, resolution, merge=False):
    from gslc.lower import lower

    meshes, t = [], time.perf_counter()
    for name, g in garments:
        try:
            meshes.append(g if isinstance(g, Exception) else lower(g, resolution=resolution, merge=merge))
        except Exception as e:  # reported as a `crashes` result by the simulator
            meshes.append(e)
    return meshes, time.perf_counter() - t


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q / 100 * (len(xs) - 1))))] if xs else float("nan")


def summary(title, results, wall):
    n = len(results)
    ok = sum(r.success for r in results)
    gc_ok = sum(r.garmentcode_success for r in results)
    labels = collections.Counter(r.label for r in results if not r.success)
    times = [r.time_s for r in results if r.frames > 0]
    frames = [r.frames for r in results if r.frames > 0]
    print(f"\n{title}")
    print("| garments | success | by GarmentCode's labels | failures | median s/garment | p90 s/garment | median frames "
          "| wall s | garments/s |")
    print("|---|---|---|---|---|---|---|---|---|")
    fails = ", ".join(f"{k} {v}" for k, v in labels.most_common()) or "none"
    print(f"| {n} | {ok}/{n} ({100 * ok / max(n, 1):.1f}%) | {gc_ok}/{n} ({100 * gc_ok / max(n, 1):.1f}%) | {fails} | "
          f"{statistics.median(times) if times else 0:.2f} | {pct(times, 90):.2f} | "
          f"{statistics.median(frames) if frames else 0:.0f} | {wall:.1f} | {n / wall:.2f} |")
    return dict(title=title, n=n, success=ok, garmentcode_success=gc_ok, failures=dict(labels),
                median_s=statistics.median(times) if times else None, p90_s=pct(times, 90),
                median_frames=statistics.median(frames) if frames else None, wall_s=wall, garments_per_s=n / wall)


def save_drape(path: Path, r, mesh):
    """The draped mesh of result `r` of BoxMesh `mesh`, with its panels (bench/render_failures.py
    draws it)."""
    import numpy as np

    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, vertices=r.vertices.astype(np.float32), faces=r.faces.astype(np.int32),
                        face_panel=np.asarray(mesh.face_panel, dtype=np.int16), panel_names=np.array(mesh.panel_names),
                        label=r.label, frames=r.frames)


def config_with(cfg, overrides: list[str]):
    """`cfg` with FIELD=VALUE overrides, each value parsed as the field's current type."""
    import dataclasses

    changes = {}
    for item in overrides:
        key, _, value = item.partition("=")
        if key not in {f.name for f in dataclasses.fields(cfg)}:
            sys.exit(f"--set: SimConfig has no field {key!r}")
        old = getattr(cfg, key)
        if isinstance(old, bool):
            changes[key] = value.lower() in ("1", "true", "yes")
        elif isinstance(old, tuple):
            changes[key] = tuple(v for v in value.split(",") if v)
        else:
            changes[key] = type(old)(value)
    return dataclasses.replace(cfg, **changes)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--garments", nargs="*", default=[], help="GSL documents or folders (default: the shared specs)")
    ap.add_argument("--body", default=str(SHARED / "bodies" / "mean_all.obj"))
    ap.add_argument("--segmentation", default=str(SHARED / "bodies" / "ggg_body_segmentation.json"),
                    help="vertex segmentation of --body for the body-part collision filters ('' for none)")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--resolution", type=float, default=1.0)
    ap.add_argument("--frames", type=int, default=None, help="frame limit (default: the protocol's 2400)")
    ap.add_argument("--only", nargs="*", default=[], help="garments of these names only (e.g. rand_07CP4LMJRJ)")
    ap.add_argument("--failures-of", metavar="REPORT", help="only the garments that failed in this --json report "
                    "(its first run), e.g. to try a --set variant on a pass's failures")
    ap.add_argument("--limit", type=int, default=None, help="first N garments only")
    ap.add_argument("--batch", type=int, default=16,
                    help="garments per solve in batched mode (refilled as they finish: gslc.sim.drape_many)")
    ap.add_argument("--mode", choices=("sequential", "batched", "both"), default="sequential")
    ap.add_argument("--json", help="write the per-garment reports and summaries here")
    ap.add_argument("--merge", action="store_true", help="lower with welded seams (default: unmerged, sewn)")
    ap.add_argument("--save-failures", metavar="DIR", help="write each failing garment's draped mesh here as "
                    "NAME.npz (vertices float32 cm, faces int32, face_panel, panel_names), to study or draw the "
                    "failure without the device (bench/render_failures.py)")
    ap.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE",
                    help="SimConfig overrides for experiments, e.g. gravity=9.81 iterations=4")
    args = ap.parse_args()

    from gslc.fileio import atomic_write_text
    from gslc.sim import SimConfig, drape_many, load_body, resolve_device

    device = resolve_device(args.device)
    body = load_body(args.body, segmentation=args.segmentation or None)
    only = list(args.only)
    if args.failures_of:
        earlier = json.loads(Path(args.failures_of).read_text())
        only += [r["name"] for r in next(iter(earlier["garments"].values())) if not r["success"]]
    garments = load_garments(args.garments, args.limit, only)
    meshes, t_lower = lower_all(garments, args.resolution, args.merge)
    names = [n for n, _ in garments]
    cfg = config_with(SimConfig(), args.set)
    import warp as wp

    card = wp.get_device(device).name
    print(f"{len(garments)} garments at {args.resolution:g} cm on {Path(args.body).name}; device {device} ({card}); "
          f"{platform.machine()}, Python {platform.python_version()}, warp {wp.__version__}; "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print(f"lowering: {t_lower:.1f} s for all ({t_lower / max(len(garments), 1) * 1e3:.0f} ms each, not in the times below)")
    t = time.perf_counter()
    drape_many(meshes[:1], body, SimConfig(max_frames=2), device, names[:1])  # compile/load the kernels
    print(f"kernel load (compile if not cached) + 2-frame warm-up: {time.perf_counter() - t:.1f} s")
    if args.set or args.merge:
        print(f"settings: {' '.join(args.set) or 'protocol defaults'}; seams {'merged' if args.merge else 'sewn'}")
    report = dict(device=device, card=card, resolution=args.resolution, settings=args.set, merged=args.merge,
                  summaries=[], garments={})
    runs = []
    if args.mode in ("sequential", "both"):
        runs.append(("sequential (one garment per solve)", 1))
    if args.mode in ("batched", "both"):
        runs.append((f"batched ({args.batch} garments per solve)", args.batch))
    for title, batch in runs:
        print(f"\n{'garment':24} {'V':>6} {'label':24} {'frames':>6} {'s':>7} {'body x':>6} {'self x':>6} "
              f"{'gap mm':>6} {'pen mm':>6}")
        t = time.perf_counter()
        results = []

        def finished(k, r, title=title, results=results):
            print(f"{r.name[:24]:24} {r.n_vertices:6d} {r.label:24} {r.frames:6d} {r.time_s:7.2f} "
                  f"{r.body_intersections:6d} {r.self_intersections:6d} {10 * r.max_stitch_gap_cm:6.1f} "
                  f"{10 * r.max_penetration_cm:6.1f}", flush=True)
            results.append(r)
            if args.save_failures and not r.success and r.vertices is not None:
                save_drape(Path(args.save_failures) / f"{r.name}.npz", r, meshes[k])
            if args.json:  # after every garment: a run stopped at a time limit keeps what it finished
                report["garments"][title] = [x.to_dict() for x in results]
                report["partial_wall_s"] = time.perf_counter() - t
                atomic_write_text(args.json, json.dumps(report, indent=1, default=float))

        drape_many(meshes, body, cfg, device, names, batch_size=batch, max_frames=args.frames, on_result=finished)
        wall = time.perf_counter() - t
        report["summaries"].append(summary(title, results, wall))
        report["garments"][title] = [r.to_dict() for r in results]
    if args.json:
        atomic_write_text(args.json, json.dumps(report, indent=1, default=float))


if __name__ == "__main__":
    main()
