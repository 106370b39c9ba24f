"""`gslc eval --sim` end to end, twice over one fresh ground-truth cache: the first run drapes
predictions and ground truths, the second only the predictions (every ground truth from the
cache). Predictions are the shared garments with vertex noise (σ = 1 mm, seeded), ground truths
the garments themselves, on GarmentCode's mean_all body with its segmentation. Prints one row per
run: wall time, ground truths from the cache, draping success overall and where the ground truth
drapes, the ground truths' success, 3D Chamfer.

    python bench/eval_sim.py --limit 8 --resolution 4            # CPU, a few minutes
    python bench/eval_sim.py --device cuda --batch 32            # the 164 at the protocol (1 cm)
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from _data import SHARED, machine, specs

ROOT = Path(__file__).resolve().parent.parent


def write_pairs(folder: Path, limit: int | None, sigma_cm: float) -> int:
    from gslc.codec.garmentcode import encode
    from gslc.document import print_gsl

    rng = np.random.default_rng(0)
    items = specs()[:limit]
    for name, spec in items:
        g = encode(spec)[0]
        noisy = replace(g, panels=tuple(replace(p, vertices=p.vertices + rng.normal(0, sigma_cm, p.vertices.shape))
                                        for p in g.panels))
        for side, garment in (("gt", g), ("pred", noisy)):
            (folder / side).mkdir(parents=True, exist_ok=True)
            (folder / side / f"{name}.gsl.json").write_text(print_gsl(garment))
    return len(items)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--limit", type=int, default=None, help="first N shared garments (default all 164)")
    ap.add_argument("--resolution", default="1")
    ap.add_argument("--frames", default=None)
    ap.add_argument("--batch", default="8")
    ap.add_argument("--device", default="cpu")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        n = write_pairs(tmp, args.limit, 0.1)
        flags = ["--sim", "--body", str(SHARED / "bodies" / "mean_all.obj"), "--segmentation",
                 str(SHARED / "bodies" / "ggg_body_segmentation.json"), "--resolution", args.resolution,
                 "--batch", args.batch, "--device", args.device, "--cache", str(tmp / "cache"), "--format", "json"]
        if args.frames:
            flags += ["--frames", args.frames]
        print(f"gslc eval --sim, {n} shared garments (predictions: vertex noise σ = 1 mm) on mean_all, "
              f"{args.resolution} cm, frames {args.frames or 'protocol'}, --batch {args.batch}, {args.device}; "
              f"{machine()}; load {os.getloadavg()[0]:.1f}")
        print("| run | wall s | GT from cache | draping success % | where GT drapes % | GT drapes % | 3D Chamfer mm |")
        print("|---|---|---|---|---|---|---|")
        for run in ("first", "second"):
            t = time.perf_counter()
            r = subprocess.run([sys.executable, "-m", "gslc", "eval", str(tmp / "pred"), str(tmp / "gt"), *flags],
                               capture_output=True, text=True, cwd=ROOT)
            wall = time.perf_counter() - t
            if r.returncode != 0:
                sys.exit(f"gslc eval failed ({r.returncode}):\n{r.stderr[-3000:]}")
            s = json.loads(r.stdout)["summary"]

            def pct(v):
                return "-" if v is None else f"{v:.1f}"

            c3 = "-" if s["chamfer_3d_mm"] is None else f"{s['chamfer_3d_mm']:.2f}"
            print(f"| {run} | {wall:.1f} | {s['gt_drapes_from_cache']}/{n} | {pct(s['draping_success'])} | "
                  f"{pct(s['draping_success_gt_draped'])} | {pct(s['gt_draping_success'])} | {c3} |", flush=True)
        print(f"labels: predictions {s['drape_labels']}, ground truths {s['gt_drape_labels']}")


if __name__ == "__main__":
    main()
