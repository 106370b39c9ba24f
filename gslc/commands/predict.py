"""`gslc predict`: garment images → GSL with a vision-language model (gslc/predict.py does the work)."""
from __future__ import annotations

import argparse
import sys
from functools import partial
from pathlib import Path

from .. import batch
from ..diagnostics import DiagnosticError, Severity
from ._common import add_batch_arguments, counts_line, emit, print_batch_error, report_item
from ._types import float_in, int_in
from .sim import add_drape_arguments, drape_settings

HELP = {"predict": "predict a garment's GSL document from its front (and back) image with a Hugging Face "
                   "vision-language model, grammar-constrained"}
EXIT_CODES = {"predict": {1: "a prediction is not a valid garment even after repair, an image cannot be read, "
                             "or with --sim a garment did not drape",
                          2: "usage or I/O error: bad flags, a model folder that does not load (GSL952, GSL953), "
                             "missing packages (GSL954), a drape that cannot run (GSL956, GSL912), unwritable "
                             "output"}}
FRONT_PATTERNS = ("*front.png", "*front.jpg")  # in a folder: each front view, its back view beside it
# the report last: a garment whose report exists is done (--skip-existing)
OUTPUTS = (".gsl.json", ".repaired.gsl.json", "_specification.json", ".pattern.png", ".report.json")
SIM_OUTPUTS = (".obj", ".sim.json")  # with --sim, before the report


def add_arguments(name, p):
    from ..grammar.export import WHITESPACE
    from ..predict import DEFAULT_MAX_NEW_TOKENS, ENGINES

    p.add_argument("inputs", nargs="+", metavar="FRONT",
                   help="front view image, or folders searched for *front.png / *front.jpg (the back view is the "
                        "same name with 'back' for the last 'front')")
    p.add_argument("--back", metavar="BACK", help="back view image (one FRONT file only)")
    p.add_argument("--model", required=True, metavar="DIR", help="a save_pretrained() folder of a Qwen2-VL / "
                                                                 "Qwen2.5-VL / Qwen3-VL family model")
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="output folder: NAME.gsl.json (NAME.repaired.gsl.json), NAME_specification.json, NAME.report.json, "
                        "NAME.pattern.png; with --sim NAME.obj and NAME.sim.json")
    p.add_argument("--max-new-tokens", type=int_in(1, 1_000_000), default=DEFAULT_MAX_NEW_TOKENS, metavar="N",
                   help=f"token budget; a document still open is completed (GSL955) (default: {DEFAULT_MAX_NEW_TOKENS})")
    p.add_argument("--constrained", action=argparse.BooleanOptionalAction, default=True,
                   help="mask every step with gslc's grammar (default); --no-constrained measures the raw model")
    p.add_argument("--engine", choices=("auto",) + ENGINES, default="auto",
                   help="grammar engine (default auto: llguidance, else xgrammar)")
    p.add_argument("--whitespace", choices=WHITESPACE, default="canonical",
                   help="grammar layout (default canonical: every space and newline forced)")
    p.add_argument("--device", help="torch device of the model, and Warp's of the drape with --sim: cpu, cuda or "
                                    "cuda:N (default: cuda when torch has it, else cpu)")
    p.add_argument("--dtype", default="auto", help="torch dtype of the weights: auto, bfloat16, float16, float32")
    p.add_argument("--sample", action="store_true", help="sample instead of greedy decoding")
    p.add_argument("--temperature", type=float_in(1e-3, 100), default=1.0, metavar="T",
                   help="sampling temperature (with --sample)")
    p.add_argument("--seed", type=int_in(0, 2**32 - 1), metavar="N", help="random seed (with --sample)")
    p.add_argument("--jobs", "-j", type=int_in(1, 64), default=1, metavar="N",
                   help="worker processes, each loading its own copy of the model (default 1)")
    p.add_argument("--sim", action="store_true",
                   help="also lower and drape each valid garment on --body (the flags below, as `gslc sim` takes "
                        "them): NAME.obj and NAME.sim.json")
    add_drape_arguments(p, device=False, batch=False)
    add_batch_arguments(p, jobs=False)


_PREDICTORS: dict = {}  # one loaded model per process and option set


def _predictor(options: tuple):
    from ..predict import Predictor

    if options not in _PREDICTORS:
        model, device, dtype, constrained, engine, whitespace = options
        _PREDICTORS[options] = Predictor(model, device=device, dtype=dtype, constrained=constrained,
                                         engine=engine, whitespace=whitespace)
    return _PREDICTORS[options]


def back_of(front: Path) -> Path:
    name = front.name
    k = name.rfind("front")
    return front.with_name(name[:k] + "back" + name[k + len("front"):])


def garment_name(rel: Path) -> Path:
    """The outputs' stem: the front image's name without `front`, its separator and suffix."""
    stem = rel.name[:rel.name.rfind("front")].rstrip("_-. ") if "front" in rel.name else rel.stem
    return rel.with_name(stem or rel.stem)


def _predicted(options: tuple, generate: dict, back: str | None, task: batch.Task) -> batch.Outcome:
    from ..predict import garment_outputs

    front = task.item.src
    back_path = Path(back) if back else back_of(front) if "front" in front.name else None
    name = garment_name(task.item.rel).name
    try:
        pred = _predictor(options).predict(front, back_path, filename=str(task.targets[0]), **generate)
    except DiagnosticError as e:
        return batch.Outcome(False, diagnostics=e.diagnostics)
    files = garment_outputs(pred, name)
    by_suffix = {t.name[len(name):]: t for t in task.targets}
    errors = [] if pred.valid else [d for d in pred.diagnostics if d.severity is Severity.ERROR][:5]
    stats = {"strict": int(pred.strict), "repaired": int(pred.repaired), "invalid": int(not pred.valid),
             "tokens": pred.tokens}
    if pred.drape is not None:
        stats["draped"] = int(pred.drape.success)
    return batch.Outcome(True, {by_suffix[s]: data for s, data in files.items()}, errors,
                         {str(task.targets[0]): pred.text or pred.raw}, stats)


def _simulation(args):
    """The checked drape of --sim on the device the model will use, before the model loads."""
    from ..predict import Simulation, default_device, drape_error

    try:
        device, body, config = drape_settings(argparse.Namespace(**{**vars(args),
                                                                    "device": args.device or default_device()}))
    except (ImportError, OSError, ValueError) as e:
        raise drape_error(e) from None
    return Simulation(body, device, config, args.resolution, args.frames)


def run(name, args) -> int:
    if args.back and (len(args.inputs) != 1 or Path(args.inputs[0]).is_dir()):
        print("gslc predict: --back goes with one FRONT image, not several or a folder", file=sys.stderr)
        return 2
    options = (args.model, args.device, args.dtype, args.constrained, args.engine, args.whitespace)
    try:  # what can be refused is, before any item: the drape's settings, then the model folder
        sim = _simulation(args) if args.sim else None
        _predictor(options)  # loaded once here (and in each --jobs worker)
    except DiagnosticError as e:
        emit(e.diagnostics, "text", None, sys.stderr)
        return 2
    generate = {"max_new_tokens": args.max_new_tokens, "do_sample": args.sample,
                "temperature": args.temperature, "seed": args.seed, "sim": sim}
    suffixes = OUTPUTS[:-1] + SIM_OUTPUTS + OUTPUTS[-1:] if sim else OUTPUTS
    try:
        items = batch.discover(args.inputs, FRONT_PATTERNS)
        tasks = batch.plan(items, args.output, lambda rel: tuple(garment_name(rel).with_name(garment_name(rel).name + s)
                                                                 for s in suffixes),
                           force=args.force, input_dirs=args.inputs)
        summary = batch.run(tasks, partial(_predicted, options, generate, args.back), jobs=args.jobs,
                            what=name, quiet=args.quiet, skip_existing=args.skip_existing,
                            report=report_item("text", quiet=False))
    except batch.BatchError as e:
        return print_batch_error(e)
    t = summary.totals
    done = summary.written
    draped = f", draped {t.get('draped', 0):.0f}/{done}" if sim else ""
    print(f"predict: {counts_line(summary)}; valid as written {t.get('strict', 0):.0f}/{done}, after repair "
          f"{t.get('repaired', 0):.0f}/{done}{draped}; {t.get('tokens', 0):.0f} tokens → {args.output}", file=sys.stderr)
    if summary.failures:
        print(batch.failure_table(summary), file=sys.stderr)
    return 1 if summary.failed or t.get("invalid", 0) or (sim and t.get("draped", 0) < done) else 0
