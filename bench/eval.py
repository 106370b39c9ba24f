"""Metrics on controlled cases over the shared garments: the encode→decode round trip (expected
~0 Chamfer, 100% stitch accuracy) and perturbations (vertex noise σ = 1/5/10 mm, dropped
stitches). Prints the table that docs/metrics.md and README show."""
from __future__ import annotations

import json
import sys
import time
from dataclasses import replace

import numpy as np

from _data import machine, specs

from gslc.codec.garmentcode import encode, garment_to_spec, spec_to_garment
from gslc.document import print_gsl
from gslc.metrics import evaluate, summarize
from gslc.parse import parse


def noisy(g, sigma_cm, rng):
    return replace(g, panels=tuple(replace(p, vertices=p.vertices + rng.normal(0, sigma_cm, p.vertices.shape))
                                   for p in g.panels))


def dropped(g, share, rng):
    keep = rng.random(len(g.stitches)) >= share
    return replace(g, stitches=tuple(s for s, k in zip(g.stitches, keep) if k))


def main(limit: int | None = None):
    items = specs()[:limit]
    exact = [spec_to_garment(s)[0] for _, s in items]
    decoded = [spec_to_garment(json.loads(json.dumps(garment_to_spec(parse(print_gsl(encode(s)[0])).garment))))[0]
               for _, s in items]
    rng = np.random.default_rng(0)
    cases = [("encode → decode round trip", decoded)]
    for mm in (1, 5, 10):
        cases.append((f"vertex noise σ = {mm} mm", [noisy(g, mm / 10, rng) for g in exact]))
    for share in (0.1, 0.3):
        cases.append((f"{int(share * 100)}% of stitches dropped", [dropped(g, share, rng) for g in exact]))
    print(f"{len(items)} shared GarmentCode garments vs their exact originals; {machine()}")
    print(f"| case | 2D Chamfer (mm) | 2D IoU (%) | stitch acc. (%) | stitch F1 (%) | panel count acc. (%) |")
    print("|---|---|---|---|---|---|")
    t = time.perf_counter()
    for name, preds in cases:
        s = summarize([evaluate(p, g) for p, g in zip(preds, exact)])
        print(f"| {name} | {s.chamfer_mm:.3f} | {s.iou:.2f} | {s.stitch_accuracy:.2f} | {s.stitch_f1:.2f} | "
              f"{s.panel_count_accuracy:.1f} |")
    n = len(cases) * len(items)
    print(f"\n{n} garment comparisons in {time.perf_counter() - t:.1f} s "
          f"({n / (time.perf_counter() - t):.1f} garments/s)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else None)
