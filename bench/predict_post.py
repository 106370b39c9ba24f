"""What `gslc predict` does to one garment after generation, timed in this process: the finish
(completion when cut, lint, repair), the outputs (GarmentCode spec, report, pattern PNG) and
writing them as one set, as its batch runner does. bench/predict.py runs it in a fresh
interpreter per row, so that its first pass is the first garment of a `gslc predict` run; the
passes after it are the later garments of a batch.

    .venv/bin/python bench/predict_post.py [--warm-up] [--cut] [--passes N] < doc.gsl.json

Prints JSON: for each pass, each stage's [wall s, CPU s]; with --warm-up, first the warm-up's
own (what the Predictor starts before loading the model, overlapping the load).
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path


def _timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, [round(time.perf_counter() - w, 4), round(time.process_time() - c, 4)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warm-up", action="store_true", help="gslc.predict.warm_up() first, waited for")
    ap.add_argument("--cut", action="store_true", help="the document is a prefix the budget cut")
    ap.add_argument("--passes", type=int, default=1)
    args = ap.parse_args()
    text = sys.stdin.read()
    import gslc.predict as gp  # imported by the command before any generation
    from gslc.fileio import write_set

    result: dict = {}
    if args.warm_up:
        result["warm_up"] = _timed(lambda: gp.warm_up().join())[1]
    passes = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.passes):
            pred, t_finish = _timed(lambda: gp.finish(text, budget_hit=args.cut))
            files, t_outputs = _timed(lambda: gp.garment_outputs(pred, "garment"))
            _, t_write = _timed(lambda: write_set({Path(tmp) / f"garment{s}": b for s, b in files.items()}))
            passes.append({"finish": t_finish, "outputs": t_outputs, "write": t_write})
    result["passes"] = passes
    print(json.dumps(result))


if __name__ == "__main__":
    main()
