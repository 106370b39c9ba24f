"""The PatternGSL paper's editing experiment on shared garments: for garments with sleeves,
four edits — panel scaling (0.8×, 1.2×), curve adjustment (sleeve Bézier/arc curvature ×1.5),
component removal (sleeves and cuffs), sleeve spread (+10 cm) — each edited pattern linted and
lowered to a box mesh at 1 cm; with --sim also draped on GarmentCode's mean_all (the body the
garments were made for, with its segmentation; CPU, lowered at 3 cm, the protocol's 2,400 frames at
most; each failed drape is named on stderr). With
--sim --drapable the garments are the first ones whose unedited pattern drapes, so the table says
whether editing keeps a garment drapable (the paper edits patterns that drape). Prints a table.

    python bench/edit.py [GARMENTS=12] [--sim [--drapable]]
"""
from __future__ import annotations

import sys
import time

from _data import SHARED, machine, specs

from gslc.codec.garmentcode import encode
from gslc.document import print_gsl
from gslc.edit import apply_edits, parse_edit
from gslc.lint import lint_text
from gslc.lower import lower
from gslc.quantize import quantize

SIM_RESOLUTION = 3.0  # --sim: cm (the protocol's 1 cm is GPU-sized)

EDITS = {
    "none (reference)": [],
    "scale 0.8×": [("scale", "0.8")],
    "scale 1.2×": [("scale", "1.2")],
    "sleeve curves ×1.5": [("curve", "x1.5@*sleeve*")],
    "remove sleeves": [("remove", "*sleeve*,*cuff*")],
    "sleeve spread +10 cm": [("spread", "10@*sleeve*,*cuff*")],
}


def main(n: int = 12, sim: bool = False, drapable: bool = False):
    sleeved = []
    for name, spec in specs():
        g, _ = encode(spec)
        if sum("sleeve" in p.name for p in g.panels) >= 2:
            sleeved.append((name, g))
    drape_sim = None
    if sim:
        from gslc.sim import drape, load_body

        bodies = SHARED / "bodies"
        body = load_body(bodies / "mean_all.obj", segmentation=bodies / "ggg_body_segmentation.json")

        def drape_sim(name, g):  # coarse: a CPU-sized drape
            return drape(lower(g, SIM_RESOLUTION, merge=False), body, name=name)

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
    print(f"{len(garments)} shared garments with sleeves × {len(EDITS)} edits; {machine()}")
    print("| edit | edited | lint clean | lowered | median vertices |" + (" draped |" if sim else ""))
    print("|---|---|---|---|---|" + ("---|" if sim else ""))
    t0 = time.perf_counter()
    for label, ops in EDITS.items():
        edited = clean = lowered = draped = 0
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
                if not r.success:
                    print(f"  {name}: {label}: {r.label} at frame {r.frames}", file=sys.stderr)
                labels[r.label] = labels.get(r.label, 0) + 1
        med = sorted(verts)[len(verts) // 2] if verts else 0
        row = f"| {label} | {edited}/{len(garments)} | {clean}/{edited} | {lowered}/{clean} | {med} |"
        print(row + (f" {draped}/{lowered} ({', '.join(f'{k} {v}' for k, v in sorted(labels.items()))}) |"
                     if sim else ""), flush=True)
    print(f"\n{time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    if "--drapable" in sys.argv and "--sim" not in sys.argv:
        sys.exit("--drapable needs --sim")
    main(int(args[0]) if args else 12, "--sim" in sys.argv, "--drapable" in sys.argv)
