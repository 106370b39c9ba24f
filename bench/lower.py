"""Lowering speed and mesh size on the 164 shared GarmentCode specs at 1 cm (one core).
Prints one row per garment (best of 3 runs of `gslc.lower.lower`, merged and unmerged) and the
medians. GarmentCode's own box mesher: median 1.1–1.3 s per garment, 13,185 vertices at 1 cm.
`python bench/lower.py [--resolution R] [--limit N]`."""
from __future__ import annotations

import argparse
import statistics
import time

from _data import machine, specs

from gslc.codec.garmentcode import encode
from gslc.lower import lower


def best_time(fn, repeat: int = 3):
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--resolution", type=float, default=1.0)
    ap.add_argument("--limit", type=int, default=None, help="first N garments only")
    args = ap.parse_args()
    garments = [(name, encode(spec)[0]) for name, spec in specs()[: args.limit]]
    print(f"{len(garments)} shared GarmentCode specs at {args.resolution:g} cm; {machine()}, one core")
    head = f"{'garment':22} {'panels':>6} {'merged ms':>9} {'unmerged ms':>11} {'V merged':>9} {'V unmerged':>10} {'faces':>7}"
    print(head)
    rows = []
    for name, g in garments:
        tm, mm = best_time(lambda: lower(g, args.resolution))
        tu, mu = best_time(lambda: lower(g, args.resolution, merge=False))
        rows.append((tm, tu, mm.n_vertices, mu.n_vertices, mm.n_faces))
        print(f"{name[:22]:22} {len(g.panels):6d} {tm * 1e3:9.1f} {tu * 1e3:11.1f} {mm.n_vertices:9d} "
              f"{mu.n_vertices:10d} {mm.n_faces:7d}")
    med = [statistics.median(c) for c in zip(*rows)]
    print(f"{'median':22} {'':6} {med[0] * 1e3:9.1f} {med[1] * 1e3:11.1f} {med[2]:9.0f} {med[3]:10.0f} {med[4]:7.0f}")
    print(f"max {max(r[0] for r in rows) * 1e3:.1f} ms merged; total {sum(r[0] for r in rows):.2f} s merged; "
          f"GarmentCode's mesher median 1.1–1.3 s → {1.1 / med[0]:.0f}–{1.3 / med[0]:.0f}× faster")


if __name__ == "__main__":
    main()
