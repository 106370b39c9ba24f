"""The PatternGSL paper's editing experiment on shared garments: for garments with sleeves,
four edits — panel scaling (0.8×, 1.2×), curve adjustment (sleeve Bézier/arc curvature ×1.5),
component removal (sleeves and cuffs), sleeve spread (+10 cm) — each edited pattern linted and
lowered to a box mesh at 1 cm; with --sim also draped on GarmentCode's mean_all (the body the
garments were made for, with its segmentation; lowered at --resolution, 3 cm by default, a
CPU-sized drape; the protocol's 1 cm with --device cuda; at most the protocol's 2,400 frames;
each failed drape is named on stderr; the last column counts successes by GarmentCode's labels
alone, as the paper's simulator gives them: DrapeResult.garmentcode_success). With --sim
--drapable the garments are the first ones whose unedited pattern drapes, so the table says
whether editing keeps a garment drapable (the paper edits patterns that drape). Prints a table.

    python bench/edit.py [GARMENTS=12] [--sim [--drapable]] [--resolution CM] [--device cuda]
    python bench/edit.py 10 --sim --drapable --resolution 1 --device cuda \
        --garments device/garments --body device/data/mean_all.obj \
        --segmentation device/data/ggg_body_segmentation.json     # where ../shared is not there
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from _data import SHARED, load_garments, machine

from gslc.document import print_gsl
from gslc.edit import apply_edits, parse_edit
from gslc.lint import lint_text
from gslc.lower import lower
from gslc.quantize import quantize

EDITS = {
    "none (reference)": [],
    "scale 0.8×": [("scale", "0.8")],
    "scale 1.2×": [("scale", "1.2")],
    "sleeve curves ×1.5": [("curve", "x1.5@*sleeve*")],
    "remove sleeves": [("remove", "*sleeve*,*cuff*")],
    "sleeve spread +10 cm": [("spread", "10@*sleeve*,*cuff*")],
}


def garments_from(folder: str | None):
    """(name, Garment) of the shared specs, or of the GSL documents in `folder` in the shared
    specs' order (sampled rand_* first, then patterns/), so both pick the same garments."""
    found = load_garments([folder] if folder else [])
    if folder:
        found.sort(key=lambda item: (not item[0].startswith("rand_"), item[0]))
    return [(name, g) for name, g in found if not isinstance(g, Exception)]


def main(n: int = 12, sim: bool = False, drapable: bool = False, resolution: float = 3.0, device: str = "cpu",
         folder: str | None = None, body_path: str | None = None, segmentation: str | None = None):
    sleeved = [(name, g) for name, g in garments_from(folder)
               if sum("sleeve" in p.name for p in g.panels) >= 2]
    drape_sim = None
    if sim:
        from gslc.sim import drape, load_body

        bodies = SHARED / "bodies"
        body = load_body(body_path or bodies / "mean_all.obj",
                         segmentation=segmentation or bodies / "ggg_body_segmentation.json")

        def drape_sim(name, g):
            return drape(lower(g, resolution, merge=False), body, device=device, name=name)

    if drapable:
        garments, tried = [], 0
        for name, g in sleeved:
            if len(garments) == n:
                break
            tried += 1
            if drape_sim(name, quantize(g)).success:
                garments.append((name, g))
        print(f"{len(garments)} of the first {tried} shared garments with sleeves drape unedited")
    else:
        garments = sleeved[:n]
    print(f"{len(garments)} shared garments with sleeves × {len(EDITS)} edits; {machine()}"
          + (f"; drapes at {resolution:g} cm on {device}" if sim else ""))
    print("garments:", " ".join(name for name, _ in garments))
    print("| edit | edited | lint clean | lowered | median vertices |" + (" draped | by GarmentCode's labels |" if sim else ""))
    print("|---|---|---|---|---|" + ("---|---|" if sim else ""))
    t0 = time.perf_counter()
    for label, ops in EDITS.items():
        edited = clean = lowered = draped = draped_gc = 0
        verts, labels = [], {}
        for name, g in garments:
            try:
                g2, _ = apply_edits(g, [parse_edit(op, arg) for op, arg in ops])
            except ValueError as e:
                print(f"  {name}: {label}: {e}", file=sys.stderr)
                continue
            edited += 1
            g2 = quantize(g2)
            if lint_text(print_gsl(g2)).has_errors:
                continue
            clean += 1
            try:
                mesh = lower(g2)
            except ValueError as e:
                print(f"  {name}: {label}: lowering failed: {e}", file=sys.stderr)
                continue
            lowered += 1
            verts.append(mesh.n_vertices)
            if drape_sim is not None:
                r = drape_sim(name, g2)
                draped += r.success
                draped_gc += r.garmentcode_success
                if not r.success:
                    print(f"  {name}: {label}: {', '.join(r.failures)} at frame {r.frames}", file=sys.stderr)
                labels[r.label] = labels.get(r.label, 0) + 1
        med = sorted(verts)[len(verts) // 2] if verts else 0
        row = f"| {label} | {edited}/{len(garments)} | {clean}/{edited} | {lowered}/{clean} | {med} |"
        print(row + (f" {draped}/{lowered} ({', '.join(f'{k} {v}' for k, v in sorted(labels.items()))}) | {draped_gc}/{lowered} |"
                     if sim else ""), flush=True)
    print(f"\n{time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("garments", nargs="?", type=int, default=12, help="how many garments with sleeves")
    ap.add_argument("--sim", action="store_true", help="also drape every edited pattern")
    ap.add_argument("--drapable", action="store_true", help="only garments whose unedited pattern drapes")
    ap.add_argument("--resolution", type=float, default=3.0, help="cm, for the drapes (lowering for lint: 1 cm)")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--garments", dest="folder", help="a folder of GSL documents (default: the shared specs)")
    ap.add_argument("--body", help="default: the shared mean_all.obj")
    ap.add_argument("--segmentation", help="default: the shared ggg_body_segmentation.json")
    a = ap.parse_args()
    if a.drapable and not a.sim:
        ap.error("--drapable needs --sim")
    main(a.garments, a.sim, a.drapable, a.resolution, a.device, a.folder, a.body, a.segmentation)
