"""Front and back pictures of draped garments saved by `bench/sim.py --save-failures DIR` (e.g.
the failures of a GPU pass, unpacked from its failures.tar.gz), on the body they were draped on,
with gslc's renderer (gslc/render/photo.py: moderngl, headless EGL).

    python bench/render_failures.py DIR -o PICTURES [--body mean_all.obj] [--size 768]

Writes PICTURES/NAME_front.png and NAME_back.png for each DIR/NAME.npz and prints one row per
garment (label, frames, vertices).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from _data import SHARED  # noqa: E402 (after the path set-up)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("drapes", help="folder of NAME.npz draped meshes")
    ap.add_argument("-o", "--output", required=True, help="folder for the pictures")
    ap.add_argument("--body", default=str(SHARED / "bodies" / "mean_all.obj"))
    ap.add_argument("--size", type=int, default=768)
    args = ap.parse_args()

    from gslc.render.mesh import Surface
    from gslc.render.photo import render_views
    from gslc.sim import load_body

    body = load_body(args.body)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    print("| garment | label | frames | vertices | pictures |\n|---|---|---|---|---|")
    for path in sorted(Path(args.drapes).glob("*.npz")):
        d = np.load(path)
        garment = Surface(d["vertices"].astype(np.float64), d["faces"].astype(np.int64),
                          d["face_panel"].astype(np.int64), tuple(str(n) for n in d["panel_names"]))
        name = path.stem
        written = render_views(garment, body, {v: out / f"{name}_{v}.png" for v in ("front", "back")}, size=args.size)
        print(f"| {name} | {d['label']} | {int(d['frames'])} | {len(garment.vertices)} | "
              f"{', '.join(p.name for p in written.values())} |", flush=True)


if __name__ == "__main__":
    main()
