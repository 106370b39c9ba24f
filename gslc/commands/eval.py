"""`gslc eval PRED GT`: the paper's metrics between predicted and ground-truth garments."""
from __future__ import annotations

import csv
import io
import json
import sys
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path

from ..codec.garmentcode import encode, read_spec
from ..diagnostics import DiagnosticError, has_errors, make
from ..parse import read_file
from ..readiness import readiness
from ..repair import repair_parsed
from ..metrics import as_dict, evaluate, summarize
from ..metrics.drape import DrapeCache, default_cache_dir, drape_pairs, drape_summary
from .. import batch
from ._common import add_batch_arguments, jobs_of, print_batch_error, report_item
from .sim import add_drape_arguments, drape_settings

HELP = {"eval": "compare predicted garments with ground truth (2D Chamfer, IoU, stitch accuracy, ...)"}
SUFFIXES = (".gsl.json", "_specification.json")


def add_arguments(name, p):
    p.add_argument("pred", help="predicted garment, or a folder of them (GSL or GarmentCode specs)")
    p.add_argument("gt", help="ground-truth garment or folder, matched to predictions by file name")
    p.add_argument("--format", choices=("table", "json", "csv"), default="table")
    p.add_argument("--per-garment", action="store_true", help="one row per garment")
    p.add_argument("--sim", action="store_true",
                   help="also drape prediction and ground truth (the flags below, as `gslc sim` takes them): "
                        "draping success, also where the ground truth drapes, and 3D Chamfer")
    add_drape_arguments(p)
    p.add_argument("--cache", metavar="DIR",
                   help="--sim: folder of cached ground-truth drapes (default $XDG_CACHE_HOME/gslc/drapes "
                        "or ~/.cache/gslc/drapes)")
    p.add_argument("--no-cache", action="store_true", help="--sim: drape every ground truth, read and write no cache")
    p.add_argument("--save-meshes", metavar="DIR",
                   help="--sim: write the draped meshes there, NAME.pred.obj and NAME.gt.obj, mirroring the "
                        "ground-truth tree")
    add_batch_arguments(p, writes=False)


def _key(path: Path) -> str:
    for s in SUFFIXES:
        if path.name.endswith(s):
            return path.name[: -len(s)]
    return path.stem


@dataclass
class Loaded:
    garment: object  # the IR garment (repaired when repair made it ready), or None
    parsed_json: bool
    strict_ready: bool  # simulator-ready as given (gslc check --strict)
    repaired_ready: bool  # simulator-ready after deterministic repair (gslc check)


def load_garment(path: Path, lower: bool = True) -> Loaded:
    """A GSL document (judged for readiness like `gslc check`) or a GarmentCode spec."""
    if path.name.endswith("_specification.json"):
        spec, _ = read_spec(path)
        if spec is None:
            return Loaded(None, False, False, False)
        g, diags = encode(spec)
        ok = g is not None and not has_errors(diags)
        return Loaded(g, True, ok, ok)
    parsed = read_file(path)
    r = readiness(parsed, lower=lower)
    g = parsed.garment if r.strict_ready else None
    if g is None and r.repaired_ready:
        g = repair_parsed(parsed).garment
    return Loaded(g or parsed.garment, parsed.document is not None, r.strict_ready, r.repaired_ready)


def _collect(arg: str) -> dict[str, Path]:
    """Garments under `arg` keyed by relative path without suffix (a/b/x for a/b/x.gsl.json), so
    that same-named garments in different folders stay apart."""
    items = batch.discover([arg], tuple("*" + s for s in SUFFIXES))
    found: dict[str, Path] = {}
    for it in items:
        key = (it.rel.parent / _key(it.rel)).as_posix()
        if key in found:
            raise batch.BatchError([replace(make("GSL901", f"{found[key]} and {it.src} are both garment {key}"),
                                            file=str(it.src))])
        found[key] = it.src
    return found


def _matched(pred: dict[str, Path], gt: dict[str, Path]) -> dict[str, Path]:
    """Predictions re-keyed to their ground truth: same relative path first; then, for the rest,
    same garment name where the name is unique on both sides (flat predictions of a nested tree)."""
    out = {k: v for k, v in pred.items() if k in gt}
    rest_gt = [k for k in gt if k not in out]
    by_name = {}
    for k in rest_gt:
        by_name.setdefault(Path(k).name, []).append(k)
    names = [Path(k).name for k in pred if k not in out]
    for k, v in pred.items():
        name = Path(k).name
        if k not in out and names.count(name) == 1 and len(by_name.get(name, ())) == 1:
            out[by_name[name][0]] = v
    return out


@dataclass
class Scored:
    """One prediction's outcome (what a worker sends back)."""
    loaded: Loaded
    score: object | None  # metrics.GarmentScore, or None when the prediction was not evaluated
    gt: object  # the ground-truth IR garment (--sim drapes it)


def _score(gt: dict[str, Path], task: batch.Task) -> batch.Outcome:
    key = task.item.rel.as_posix()
    g_gt = load_garment(gt[key], lower=False).garment
    if g_gt is None:
        d = replace(make("GSL006", f"ground truth {gt[key]} cannot be read as a garment"), file=str(gt[key]))
        return batch.Outcome(False, diagnostics=[d])
    p = load_garment(task.item.src)
    score, diags = None, []
    if p.garment is not None:
        try:
            score = evaluate(p.garment, g_gt, key)
        except DiagnosticError as e:  # too long to sample (GSL910): counted as not evaluated
            diags = [replace(d, file=str(task.item.src)) for d in e.diagnostics]
    return batch.Outcome(True, diagnostics=diags, stats=dict(evaluated=int(score is not None)),
                         result=Scored(p, score, g_gt))


def run(name, args) -> int:
    try:
        pred, gt = _collect(args.pred), _collect(args.gt)
    except batch.BatchError as e:
        return print_batch_error(e)
    if len(pred) == 1 and len(gt) == 1:  # two files: compare them whatever their names
        pred = {next(iter(gt)): next(iter(pred.values()))}
    pred = _matched(pred, gt)
    common = sorted(set(pred) & set(gt))
    if not common:
        print("gslc eval: no prediction has a ground truth of the same name", file=sys.stderr)
        return 2
    tasks = [batch.Task(batch.Item(pred[k], Path(k)), ()) for k in common]
    sim_settings = mesh_tasks = None
    if args.sim:  # what draping needs is checked before hours of scoring
        try:
            sim_settings = drape_settings(args)  # (device, body, SimConfig)
            mesh_tasks = _mesh_tasks(tasks, args) if args.save_meshes else None
        except ImportError as e:
            print(f"gslc eval: --sim needs warp-lang ({e}); install with `pip install -e '.[sim]'`", file=sys.stderr)
            return 2
        except (OSError, ValueError) as e:
            print(f"gslc eval: --sim: {e}", file=sys.stderr)
            return 2
        except batch.BatchError as e:
            return print_batch_error(e)
    elif args.save_meshes:
        print("gslc eval: --save-meshes needs --sim (it writes the draped meshes)", file=sys.stderr)
        return 2
    results: dict[str, Scored] = {}

    def collect(task, out, write):
        report_item(quiet=args.quiet)(task, out, write)
        if out.ok:
            results[task.item.rel.as_posix()] = out.result

    summary_run = batch.run(tasks, partial(_score, gt), jobs=jobs_of(args), what="eval", quiet=args.quiet,
                            report=collect)
    if summary_run.failed:
        print(batch.failure_table(summary_run), file=sys.stderr)
        return 2
    loaded = [results[k].loaded for k in common]
    scores = [results[k].score for k in common if results[k].score is not None]
    n = len(common)
    if not scores:
        print(f"gslc eval: none of the {n} prediction(s) could be evaluated "
              f"({sum(x.parsed_json for x in loaded)} parsed, {sum(x.repaired_ready for x in loaded)} ready after "
              f"repair): no metrics to report", file=sys.stderr)
        return 1
    report = as_dict(summarize(scores))
    report.update(predictions=n, unmatched_predictions=len(set(pred) - set(gt)),
                  parse_valid=sum(x.parsed_json for x in loaded) / n * 100,
                  strict_ready=sum(x.strict_ready for x in loaded) / n * 100,
                  repaired_ready=sum(x.repaired_ready for x in loaded) / n * 100,
                  evaluated=len(scores) / n * 100)
    rows = {s.name: as_dict(s) for s in scores}
    if sim_settings is not None:
        try:
            drapes = _drape(common, results, sim_settings, mesh_tasks, args)
        except batch.BatchError as e:
            return print_batch_error(e)
        report.update(drape_summary(drapes))
        report["drape_cache"] = None if args.no_cache else str(_cache_dir(args))
        for d in drapes:
            if d.name in rows:
                rows[d.name].update(d.row())
    _print(report, list(rows.values()), args)
    return 0


def _cache_dir(args) -> Path:
    return Path(args.cache) if args.cache else default_cache_dir()


def _mesh_tasks(tasks, args) -> list[batch.Task]:
    """Where --save-meshes writes each pair's draped meshes (checked before anything is done)."""
    def outputs(rel: Path) -> tuple[Path, ...]:
        return rel.with_name(f"{rel.name}.pred.obj"), rel.with_name(f"{rel.name}.gt.obj")

    return batch.plan([t.item for t in tasks], args.save_meshes, outputs, input_dirs=[args.pred, args.gt])


def _drape(common, results, settings, mesh_tasks, args):
    """Every pair draped (gslc.metrics.drape.drape_pairs), with a progress bar of the pairs done
    and the predictions that failed to drape; the draped meshes written as each pair completes."""
    from ..lower.export import obj_bytes

    device, body, config = settings
    pairs = [(k, results[k].loaded.garment if results[k].loaded.repaired_ready else None, results[k].gt)
             for k in common]
    progress = batch.Progress(len(pairs), "eval --sim", on=sys.stderr.isatty() and not args.quiet,
                              unit=" garments", failures="failed to drape")
    failed = 0
    warned = []

    def on_pair(i, d, m_pred, m_gt):
        nonlocal failed
        failed += not d.pred_success
        if mesh_tasks is not None:
            files = {}
            for target, mesh, r in zip(mesh_tasks[i].targets, (m_pred, m_gt), (d.pred, d.gt)):
                if mesh is not None:
                    files[target] = obj_bytes(mesh, f"gslc eval --sim: {r.label} after {r.frames} frames")
            batch.write_outcome(mesh_tasks[i], batch.Outcome(True, files))
        progress.step(failed)

    def on_cache_error(e: OSError):
        if not warned:
            warned.append(e)
            progress.write(f"gslc eval: cannot write the drape cache ({e.filename or _cache_dir(args)}: "
                           f"{e.strerror or e}); ground-truth drapes are not kept")

    cache = None if args.no_cache else DrapeCache(_cache_dir(args))
    try:
        with batch.interruptible():
            return drape_pairs(pairs, body, config, device, args.resolution, args.frames, args.batch, cache,
                               on_pair, on_cache_error)
    finally:
        progress.close()


COLUMNS = ("chamfer_mm", "iou", "iou_garment", "stitch_accuracy", "stitch_precision", "stitch_recall",
           "stitch_f1", "placement_error_mm", "rotation_error_deg")
SIM_COLUMNS = ("drape", "drape_gt", "chamfer_3d_mm")  # with --sim


def _cell(v) -> str:
    return "" if v is None else f"{v:.4f}" if isinstance(v, float) else str(v)


def _print(report: dict, rows: list[dict], args):
    """`report`: the summary (2D, reliability and, with --sim, draping metrics side by side);
    `rows`: one dict per evaluated garment, the same way."""
    sim_columns = SIM_COLUMNS if args.sim else ()
    if args.format == "json":
        out = {"summary": report}
        if args.per_garment:
            out["garments"] = rows
        print(json.dumps(out, indent=1))
        return
    if args.format == "csv":
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(("garment", "pred_panels", "gt_panels") + COLUMNS + sim_columns)
        for d in rows if args.per_garment else []:
            w.writerow([d["name"], d["pred_panels"], d["gt_panels"]] + [_cell(d[c]) for c in COLUMNS + sim_columns])
        w.writerow(["ALL", "", ""] + [_cell(report[c]) for c in COLUMNS]
                   + [_cell(report["draping_success"]), _cell(report["gt_draping_success"]),
                      _cell(report["chamfer_3d_mm"])][:len(sim_columns)])
        sys.stdout.write(buf.getvalue())
        return
    if args.per_garment:
        width = {"drape": 23, "drape_gt": 23}  # the longest label: cloth_self_intersection
        print(f"{'garment':24} {'panels':>9} " + " ".join(f"{c[:12]:>{width.get(c, 12)}}" for c in COLUMNS + sim_columns))
        for d in rows:
            cells = [f"{d[c]:12.3f}" for c in COLUMNS] + [f"{_cell(d[c]):>{width.get(c, 12)}}" for c in sim_columns]
            print(f"{d['name'][:24]:24} {d['pred_panels']:>4}/{d['gt_panels']:<4} " + " ".join(cells))
    e = report
    print(f"{e['garments']} garments evaluated ({e['predictions']} predictions with a ground truth)")
    print(f"  2D Chamfer        {e['chamfer_mm']:10.3f} mm")
    print(f"  2D IoU            {e['iou']:10.2f} %   (garment-level {e['iou_garment']:.2f} %)")
    print(f"  stitch accuracy   {e['stitch_accuracy']:10.2f} %   (precision {e['stitch_precision']:.2f}, "
          f"recall {e['stitch_recall']:.2f}, F1 {e['stitch_f1']:.2f})")
    print(f"  panel count acc.  {e['panel_count_accuracy']:10.2f} %")
    print(f"  placement error   {e['placement_error_mm']:10.3f} mm, rotation {e['rotation_error_deg']:.3f} deg")
    print(f"  parse valid       {e['parse_valid']:10.2f} %")
    print(f"  simulator-ready   {e['strict_ready']:10.2f} % strict, {e['repaired_ready']:.2f} % after repair")
    if args.sim:
        n, ok = e["predictions"], e["gt_draped"]
        labels = ", ".join(f"{k} {v}" for k, v in e["drape_labels"].items())
        print(f"  draping success   {e['draping_success']:10.2f} %   ({e['draped']} of {n}: {labels})")
        where = (f"{e['draping_success_gt_draped']:10.2f} %   ({e['draped_where_gt_draped']} of the {ok}"
                 if ok else f"{'-':>10}     (none of the")
        print(f"   where GT drapes  {where} whose ground truth drapes)")
        gt_labels = ", ".join(f"{k} {v}" for k, v in e["gt_drape_labels"].items())
        print(f"  GT draping        {e['gt_draping_success']:10.2f} %   ({ok} of {n}: {gt_labels}; "
              f"{e['gt_drapes_from_cache']} from the cache)")
        c3 = e["chamfer_3d_mm"]
        print(f"  3D Chamfer        {c3:10.3f} mm  (over the {e['chamfer_3d_pairs']} pairs that both drape)"
              if c3 is not None else "  3D Chamfer        (no pair where both drape)")
