"""`gslc eval PRED GT`: the paper's metrics between predicted and ground-truth garments."""
from __future__ import annotations

import csv
import io
import json
import sys
from pathlib import Path

from ..codec.garmentcode import encode
from ..diagnostics import has_errors
from ..lint import lint_file
from ..metrics import as_dict, evaluate, summarize
from ._common import expand_inputs

HELP = {"eval": "compare predicted garments with ground truth (2D Chamfer, IoU, stitch accuracy, ...)"}
SUFFIXES = (".gsl.json", "_specification.json")


def add_arguments(name, p):
    p.add_argument("pred", help="predicted garment, or a folder of them (GSL or GarmentCode specs)")
    p.add_argument("gt", help="ground-truth garment or folder, matched to predictions by file name")
    p.add_argument("--format", choices=("table", "json", "csv"), default="table")
    p.add_argument("--per-garment", action="store_true", help="one row per garment")


def _key(path: Path) -> str:
    for s in SUFFIXES:
        if path.name.endswith(s):
            return path.name[: -len(s)]
    return path.stem


def load_garment(path: Path):
    """(garment or None, parsed-as-JSON?, lint-clean?) for a GSL document or a GarmentCode spec."""
    if path.name.endswith("_specification.json"):
        try:
            g, diags = encode(json.loads(path.read_bytes()))
        except (OSError, ValueError):
            return None, False, False
        return g, True, g is not None and not has_errors(diags)
    res = lint_file(path)
    parsed_json = res.parsed.document is not None
    return res.garment, parsed_json, res.garment is not None and not res.has_errors


def _collect(arg: str) -> tuple[dict[str, Path], list[str]]:
    files, problems = expand_inputs([arg], tuple("*" + s for s in SUFFIXES))
    return {_key(f): f for f in files}, problems


def run(name, args) -> int:
    pred, p1 = _collect(args.pred)
    gt, p2 = _collect(args.gt)
    for pr in p1 + p2:
        print(f"gslc eval: {pr}", file=sys.stderr)
    if p1 or p2:
        return 2
    if len(pred) == 1 and len(gt) == 1:  # two files: compare them whatever their names
        pred = {next(iter(gt)): next(iter(pred.values()))}
    common = sorted(set(pred) & set(gt))
    if not common:
        print("gslc eval: no prediction has a ground truth of the same name", file=sys.stderr)
        return 2
    scores, parsed, clean = [], 0, 0
    for key in common:
        g_gt, _, _ = load_garment(gt[key])
        if g_gt is None:
            print(f"gslc eval: ground truth {gt[key]} cannot be read", file=sys.stderr)
            return 2
        g_pred, ok_json, ok_lint = load_garment(pred[key])
        parsed += ok_json
        clean += ok_lint
        if g_pred is not None:
            scores.append(evaluate(g_pred, g_gt, key))
    summary = summarize(scores)
    n = len(common)
    summary.extra = {"predictions": n, "unmatched_predictions": len(set(pred) - set(gt)),
                     "parse_valid": parsed / n * 100, "lint_clean": clean / n * 100,
                     "evaluated": len(scores) / n * 100}
    _print(summary, scores, args)
    return 0


COLUMNS = ("chamfer_mm", "iou", "iou_garment", "stitch_accuracy", "stitch_precision", "stitch_recall",
           "stitch_f1", "placement_error_mm", "rotation_error_deg")


def _print(summary, scores, args):
    if args.format == "json":
        out = {"summary": as_dict(summary)}
        if args.per_garment:
            out["garments"] = [as_dict(s) for s in scores]
        print(json.dumps(out, indent=1))
        return
    if args.format == "csv":
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(("garment", "pred_panels", "gt_panels") + COLUMNS)
        rows = scores if args.per_garment else []
        for s in rows:
            d = as_dict(s)
            w.writerow([s.name, s.pred_panels, s.gt_panels] + [f"{d[c]:.4f}" for c in COLUMNS])
        d = as_dict(summary)
        w.writerow(["ALL", "", ""] + [f"{d[c]:.4f}" for c in COLUMNS])
        sys.stdout.write(buf.getvalue())
        return
    if args.per_garment:
        print(f"{'garment':24} {'panels':>9} " + " ".join(f"{c[:12]:>12}" for c in COLUMNS))
        for s in scores:
            d = as_dict(s)
            print(f"{s.name[:24]:24} {s.pred_panels:>4}/{s.gt_panels:<4} " + " ".join(f"{d[c]:12.3f}" for c in COLUMNS))
    e = summary.extra
    print(f"{summary.garments} garments evaluated ({e['predictions']} predictions with a ground truth)")
    print(f"  2D Chamfer        {summary.chamfer_mm:10.3f} mm")
    print(f"  2D IoU            {summary.iou:10.2f} %   (garment-level {summary.iou_garment:.2f} %)")
    print(f"  stitch accuracy   {summary.stitch_accuracy:10.2f} %   (precision {summary.stitch_precision:.2f}, "
          f"recall {summary.stitch_recall:.2f}, F1 {summary.stitch_f1:.2f})")
    print(f"  panel count acc.  {summary.panel_count_accuracy:10.2f} %")
    print(f"  placement error   {summary.placement_error_mm:10.3f} mm, rotation {summary.rotation_error_deg:.3f} deg")
    print(f"  parse valid       {e['parse_valid']:10.2f} %   lint clean {e['lint_clean']:.2f} %")
