"""`gslc encode`, `gslc decode`, `gslc roundtrip`: GarmentCode specifications ↔ GSL."""
from __future__ import annotations

import json
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

from ..codec.fidelity import count_tokens
from ..codec.garmentcode import encode, garment_to_spec
from ..diagnostics import Severity, has_errors, make
from ..document import MAX_SAMPLES, print_gsl
from ..fileio import atomic_write_text
from ..ir import DEFAULT_SAMPLES, DEFAULT_SCALE, Meta
from ..parse import read_file
from ._common import Progress, emit, expand_inputs

HELP = {
    "encode": "GarmentCode specification(s) → canonical GSL",
    "decode": "GSL document(s) → GarmentCode specification(s)",
    "roundtrip": "fidelity report of encode → decode on GarmentCode specifications",
}
SPEC_SUFFIX = "_specification.json"
GSL_SUFFIX = ".gsl.json"


def add_arguments(name, p):
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="files or folders")
    if name in ("encode", "decode"):
        p.add_argument("-o", "--output", help="output file (one input) or folder; default: stdout for one file")
    if name == "encode":
        p.add_argument("--scale", type=float, default=DEFAULT_SCALE, help=f"σ (default {DEFAULT_SCALE})")
        p.add_argument("--samples", type=int, default=DEFAULT_SAMPLES, help=f"N_s (default {DEFAULT_SAMPLES})")
        p.add_argument("--compact", action="store_true", help="write the compact layout")
    if name == "roundtrip":
        p.add_argument("--format", choices=("text", "json"), default="text")
        p.add_argument("--per-garment", action="store_true", help="one row per garment")


def _stem(path: Path, suffix: str) -> str:
    n = path.name
    if n.endswith(suffix):
        return n[: -len(suffix)]
    return n[:-5] if n.endswith(".json") else n


def _output_path(src: Path, args, n_inputs: int, out_suffix: str, in_suffix: str) -> Path | None:
    if args.output is None:
        return None
    out = Path(args.output)
    if n_inputs == 1 and out.suffix == ".json" and not out.is_dir():
        return out
    return out / (_stem(src, in_suffix) + out_suffix)


def run(name, args) -> int:
    if name == "roundtrip":
        return _roundtrip(args)
    if name == "encode" and (args.scale <= 0 or not 1 <= args.samples <= MAX_SAMPLES):
        print(f"gslc encode: --scale must be > 0 and --samples in 1..{MAX_SAMPLES}", file=sys.stderr)
        return 2
    pattern = ("*" + SPEC_SUFFIX,) if name == "encode" else ("*" + GSL_SUFFIX,)
    files, problems = expand_inputs(args.inputs, pattern)
    for pr in problems:
        print(f"gslc {name}: {pr}", file=sys.stderr)
    if problems:
        return 2
    if len(files) > 1 and args.output is None:
        print(f"gslc {name}: several inputs need -o FOLDER", file=sys.stderr)
        return 2
    rc, t0 = 0, time.perf_counter()
    totals = dict(garments=0, panels=0, stitches=0, characters=0, tokens=0, failed=0)
    progress = Progress(len(files), name)
    for f in files:
        progress.step(f.name)
        if name == "encode":
            text, diags, g = _encode_one(f, args)
            out = _output_path(f, args, len(files), GSL_SUFFIX, SPEC_SUFFIX)
        else:
            text, diags, g = _decode_one(f)
            out = _output_path(f, args, len(files), SPEC_SUFFIX, GSL_SUFFIX)
        shown = [d for d in diags if d.severity is not Severity.INFO]
        if shown:
            progress.close()
            emit(shown, "text", None, sys.stderr)
        if text is None:
            totals["failed"] += 1
            rc = 1
            continue
        totals["garments"] += 1
        totals["panels"] += len(g.panels)
        totals["stitches"] += len(g.stitches)
        totals["characters"] += len(text)
        if name == "encode":
            totals["tokens"] += count_tokens(text)
        if out is None:
            sys.stdout.write(text)
        else:
            atomic_write_text(out, text)
    progress.close()
    dt = time.perf_counter() - t0
    if args.output is not None or len(files) > 1:
        extra = ""
        if name == "encode":
            extra = f", {totals['characters']} characters, {totals['tokens']} lexical tokens"
        print(f"{name}: {totals['garments']} garments, {totals['panels']} panels, {totals['stitches']} stitches"
              f"{extra}; {totals['failed']} failed; {dt:.2f} s ({totals['garments'] / max(dt, 1e-9):.0f} garments/s)"
              + (f" → {args.output}" if args.output else ""), file=sys.stderr)
    return rc


def _encode_one(f: Path, args):
    try:
        spec = json.loads(f.read_bytes())
    except (OSError, ValueError) as e:
        return None, [replace(make("GSL701", f"cannot read a JSON specification: {e}", ()), file=str(f))], None
    g, diags = encode(spec, Meta(scale=args.scale, samples=args.samples))
    diags = [replace(d, file=str(f)) for d in diags]
    if g is None:
        return None, diags, None
    return print_gsl(g, compact=args.compact), diags, g


def _decode_one(f: Path):
    parsed = read_file(f)
    if parsed.garment is None or has_errors(parsed.diagnostics):
        return None, parsed.diagnostics, None
    return json.dumps(garment_to_spec(parsed.garment), indent=1) + "\n", parsed.diagnostics, parsed.garment


def _roundtrip(args) -> int:
    from ..codec.fidelity import as_row, roundtrip

    files, problems = expand_inputs(args.inputs, ("*" + SPEC_SUFFIX,))
    for pr in problems:
        print(f"gslc roundtrip: {pr}", file=sys.stderr)
    if problems:
        return 2
    rows, rc = [], 0
    for f in files:
        try:
            spec = json.loads(f.read_bytes())
            rows.append(roundtrip(spec, _stem(f, SPEC_SUFFIX)))
        except Exception as e:  # a spec the encoder rejects: report it, keep going
            print(f"{f}: cannot round-trip: {type(e).__name__}: {e}", file=sys.stderr)
            rc = 1
    if args.format == "json":
        print(json.dumps([as_row(r) for r in rows], indent=1))
    else:
        cols = ("vertex_max_mm", "vertex_mean_mm", "curve_max_mm", "control_max_mm", "translation_max_mm",
                "rotation_max_deg")
        if args.per_garment:
            print("garment".ljust(28) + " ".join(c[:14].rjust(14) for c in cols) + "  stitches types labels")
            for r in rows:
                d = as_row(r)
                print(r.name[:28].ljust(28) + " ".join(f"{d[c]:14.4f}" for c in cols) +
                      f"  {'ok' if r.stitches_equal else 'DIFF':>8} {'ok' if r.types_equal else 'DIFF':>5}"
                      f" {'ok' if r.labels_equal else 'DIFF':>6}")
        if rows:
            print(f"{len(rows)} garments: " + ", ".join(
                f"{c} max {max(as_row(r)[c] for r in rows):.4f}" for c in cols))
            print(f"stitch sets equal {sum(r.stitches_equal for r in rows)}/{len(rows)}, edge types equal "
                  f"{sum(r.types_equal for r in rows)}/{len(rows)}, labels equal {sum(r.labels_equal for r in rows)}"
                  f"/{len(rows)}; median {statistics.median(r.characters for r in rows):.0f} characters, "
                  f"{statistics.median(r.tokens for r in rows):.0f} lexical tokens")
    if any(not r.ok() for r in rows):
        rc = 1
    return rc
