"""`gslc sim`: drape GSL garments on a body (docs/simulation.md).

One input: DIR/NAME.obj (the draped mesh) and DIR/NAME.sim.json (the report). Several inputs
(files or folders): the same per garment, kept going past failures, plus DIR/summary.json and a
summary table (success rate, also by GarmentCode's labels; failure labels) on stdout. Exit code
0 when every garment draped, 1 when some failed, 2 on a usage or I/O error."""
from __future__ import annotations

import collections
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

from ..diagnostics import Severity, has_errors
from .. import batch
from ..fileio import write_set
from ._common import add_batch_arguments, emit, print_batch_error, stem_of
from ._types import FRAMES, RESOLUTION_CM, int_in

HELP = {"sim": "drape GSL garment(s) on a body with the Warp cloth solver (CPU or CUDA)"}
GSL_SUFFIX = ".gsl.json"


def add_arguments(name, p):
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="GSL documents or folders of *.gsl.json")
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="output folder (the input tree is mirrored under it)")
    add_drape_arguments(p)
    p.add_argument("--format", default="obj", choices=("obj", "ply", "glb"), help="draped mesh format")
    p.add_argument("--quiet", "-q", action="store_true", help="no per-garment lines or progress on stderr")
    add_batch_arguments(p, quiet=False, jobs=False)  # garments run together through --batch, not processes


def add_drape_arguments(p, *, device: bool = True, batch: bool = True) -> None:
    """The flags that choose the body, the device and how garments drape (`gslc eval --sim`
    drapes with the same ones, `gslc predict --sim` too, without --device, which it has for the
    model and the drape, and --batch: it drapes each garment as it is generated); `drape_settings`
    reads them."""
    p.add_argument("--body", metavar="FILE", help="body mesh (OBJ, or what trimesh reads); "
                                                  "default: the built-in procedural mannequin")
    p.add_argument("--body-units", default="m", choices=("m", "dm", "cm", "mm"),
                   help="units of --body (default m, like GarmentCode's mean_all.obj)")
    p.add_argument("--up-axis", default="y", choices=("y", "z"), help="up axis of --body (default y)")
    p.add_argument("--segmentation", metavar="JSON",
                   help="vertex segmentation of --body (GarmentCode's ggg_body_segmentation.json for the "
                        "mean_all bodies), for --pass-through-arms")
    p.add_argument("--pass-through-arms", action="store_true",
                   help="while the seams close, panels other than sleeves and cuffs pass through the arms "
                        "(GarmentCode's body collision filter; a loaded --body needs --segmentation). Off by "
                        "default: at 1 cm it leaves tops crossed through their own sleeves")
    if device:
        p.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N (default cpu)")
    p.add_argument("--frames", type=FRAMES, default=None, help="frame limit (default: the protocol's 2400)")
    p.add_argument("--resolution", type=RESOLUTION_CM, default=1.0, help="mesh edge length in cm (default 1)")
    if batch:
        p.add_argument("--batch", type=int_in(1, 10_000), default=1, metavar="N",
                       help="garments simulated together in one solve (GPU throughput; default 1)")
    p.add_argument("--physical-gravity", action="store_true",
                   help="g = 981 cm/s² without GarmentCode's drag and 25 cm/s cap (default: GarmentCode's "
                        "dynamics, 9.81 cm/s², as its simulator runs them)")
    p.add_argument("--untangle", action="store_true",
                   help="move cloth that crossed itself back through every 5 frames, never into the body "
                        "(gslc.sim.untangle; off by default: on the shared garments it draped one more of 164 "
                        "at 60 %% of the batched throughput, before it learnt to leave alone the garments it does "
                        "not help; docs/simulation.md, Untangling)")


def drape_settings(args):
    """(device, body, SimConfig) from the flags of `add_drape_arguments`. Raises ImportError without
    warp-lang, ValueError or OSError for a device, body or combination of flags that cannot be had."""
    from .. import sim

    if args.pass_through_arms and args.body and not args.segmentation:
        raise ValueError("--pass-through-arms needs --segmentation for --body (which faces are arms)")
    device = sim.resolve_device(args.device)
    body = (sim.load_body(args.body, args.body_units, args.up_axis, segmentation=args.segmentation)
            if args.body else sim.mannequin())
    config = sim.SimConfig().with_physical_gravity() if args.physical_gravity else sim.SimConfig()
    if args.pass_through_arms:
        config = replace(config, sewing_ignores=sim.ARMS)
    if args.untangle:
        config = replace(config, untangle_frames=5)
    return device, body, config


def _lower_file(path: Path, resolution: float):
    """The unmerged BoxMesh of a GSL file, or an Exception saying why not (printed diagnostics)."""
    from ..lower import LoweringError, lower
    from ..parse import read_file

    res = read_file(path)
    diags = [d for d in res.diagnostics if d.severity is not Severity.INFO]
    if res.garment is None or has_errors(diags):
        emit([d for d in diags if d.severity is Severity.ERROR], "text", {res.filename: res.text}, sys.stderr)
        return ValueError(f"{path.name}: not a valid GSL document")
    try:
        return lower(res.garment, resolution=resolution, merge=False)
    except (LoweringError, ValueError) as e:
        return e


def _summary(summary: dict, results) -> str:
    """The success table of a run's `summary` (counts) and its per-garment `results`."""
    n, ok, ok_gc = summary["garments"], summary["success"], summary["garmentcode_success"]
    failures = collections.Counter({k: v for k, v in summary["labels"].items() if k != "success"})
    lines = ["| garments | success | rate | by GarmentCode's labels | failures |", "|---|---|---|---|---|",
             f"| {n} | {ok} | {100 * ok / max(n, 1):.1f}% | {ok_gc} ({100 * ok_gc / max(n, 1):.1f}%) | "
             f"{', '.join(f'{k} {v}' for k, v in failures.most_common()) or 'none'} |", "",
             "| garment | label | frames | s | body x | self x | stitch gap mm | penetration mm |",
             "|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r.name} | {r.label} | {r.frames} | {r.time_s:.2f} | {r.body_intersections} | "
                     f"{r.self_intersections} | {10 * r.max_stitch_gap_cm:.1f} | {10 * r.max_penetration_cm:.1f} |")
    return "\n".join(lines)


def run(name, args) -> int:  # numeric flags are checked by their argparse types (_types.py)
    out_dir = Path(args.output)

    def outputs(rel: Path) -> tuple[Path, ...]:  # the report last: a garment is done when it exists
        stem = rel.parent / stem_of(rel.name, GSL_SUFFIX)
        return stem.with_name(f"{stem.name}.{args.format}"), stem.with_name(f"{stem.name}.sim.json")

    try:
        items = batch.discover(args.inputs, ("*" + GSL_SUFFIX,))
        planned = batch.plan(items, args.output, outputs, force=args.force, input_dirs=args.inputs)
        tasks, skipped = batch.pending(planned, args.skip_existing)
    except batch.BatchError as e:
        return print_batch_error(e)
    stems = [t.targets[-1].name.removesuffix(".sim.json") for t in tasks]
    try:
        from .. import sim

        device, body, config = drape_settings(args)
    except ImportError as e:
        print(f"gslc sim: needs warp-lang ({e}); install with `pip install -e '.[sim]'`", file=sys.stderr)
        return 2
    except (OSError, ValueError) as e:
        print(f"gslc sim: {e}", file=sys.stderr)
        return 2
    meshes = [_lower_file(t.item.src, args.resolution) for t in tasks]
    tty = sys.stderr.isatty() and not args.quiet

    def progress(frame, active):
        if tty and frame % 10 == 0:
            label = stems[0] if len(tasks) == 1 else f"{len(tasks)} garments"
            sys.stderr.write(f"\r{label[:40]:<40} frame {frame:5d}, {active} simulating")
            sys.stderr.flush()

    t0 = time.perf_counter()
    whole_run = (out_dir / "summary.json", out_dir / "summary.md")
    batch.remove_stale(whole_run)  # an interrupted rerun must not leave the old summary beside new files

    def finished(k, r):  # write each garment's outputs as soon as it is done
        if tty:
            sys.stderr.write("\r" + " " * 70 + "\r")
        files = {tasks[k].targets[-1]: (json.dumps(r.to_dict(), indent=1) + "\n").encode()}
        if r.vertices is not None:
            files[tasks[k].targets[0]] = _mesh_bytes(replace(meshes[k], vertices=r.vertices), args.format, r)
        batch.write_outcome(tasks[k], batch.Outcome(True, files))
        if not args.quiet:
            more = f" ({r.detail})" if r.detail else ""
            print(f"{r.name}: {r.label} after {r.frames} frames, {r.time_s:.1f} s{more}", file=sys.stderr)

    try:
        with batch.interruptible():
            results = sim.drape_many(meshes, body, config, device, stems, batch_size=args.batch,
                                     max_frames=args.frames, progress=progress, on_result=finished)
    except batch.BatchError as e:
        return print_batch_error(e)
    if len(items) > 1:
        done = {t.targets[-1] for t in tasks}
        results = [_earlier_result(t.targets[-1]) for t in planned if t.targets[-1] not in done] + results
        summary = dict(garments=len(results), success=sum(r.success for r in results),
                       garmentcode_success=sum(r.garmentcode_success for r in results), device=device,
                       wall_s=time.perf_counter() - t0, labels=dict(collections.Counter(r.label for r in results)),
                       skipped=skipped, results=[r.to_dict() for r in results])
        table = _summary(summary, results)
        print(table)
        if skipped:
            print(f"{skipped} garment(s) draped by an earlier run: their reports are read back into this summary")
        try:
            write_set({whole_run[0]: (json.dumps(summary, indent=1) + "\n").encode(),
                       whole_run[1]: (table + "\n").encode()})
        except OSError as e:
            print(f"gslc sim: cannot write {e.filename or out_dir}: {e.strerror or e}", file=sys.stderr)
            return 2
    return 0 if all(r.success for r in results) else 1


def _earlier_result(report: Path):
    """The DrapeResult an earlier run wrote to `report` (for the summary of a resumed run)."""
    from dataclasses import fields

    from ..sim import DrapeResult

    d = json.loads(report.read_text())
    return DrapeResult(**{f.name: d[f.name] for f in fields(DrapeResult) if f.name in d})


def _mesh_bytes(mesh, fmt, r) -> bytes:
    from ..lower.export import mesh_bytes

    return mesh_bytes(mesh, fmt, f"gslc sim: {r.label}, {r.frames} frames on {r.device}")
