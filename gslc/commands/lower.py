"""`gslc lower`: GSL document(s) → simulation-ready box mesh files (docs/lowering.md)."""
from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

from ..diagnostics import Severity, has_errors
from ..fileio import atomic_write_bytes
from ._common import Progress, emit, expand_inputs

HELP = {"lower": "GSL document(s) → box mesh (OBJ/PLY/GLB) and an NPZ sidecar for the simulator"}
GSL_SUFFIX = ".gsl.json"
SIDECAR_SUFFIX = ".boxmesh.npz"


def add_arguments(name, p):
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="GSL documents or folders of *.gsl.json")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    p.add_argument("--resolution", type=float, default=1.0, help="target edge length in cm (default 1)")
    seams = p.add_mutually_exclusive_group()
    seams.add_argument("--unmerged", dest="merged", action="store_false",
                       help="keep each panel's vertices; the sidecar lists the seam pairs (default)")
    seams.add_argument("--merged", dest="merged", action="store_true",
                       help="weld stitched vertices into one (GarmentCode's box mesh)")
    p.set_defaults(merged=False)
    p.add_argument("--format", default="obj", metavar="LIST", help="mesh formats, comma-separated: obj,ply,glb "
                                                                  "(default obj)")
    p.add_argument("--rotation-order", default="xyz", metavar="ORDER",
                   help="xyz: R = Rx·Ry·Rz, as GarmentCode's programs write rotations (default); "
                        "mesher: R = Rz·Ry·Rx, as GarmentCode's box mesher reads them")


def _stem(path: Path) -> str:
    n = path.name
    return n[: -len(GSL_SUFFIX)] if n.endswith(GSL_SUFFIX) else path.stem


def run(name, args) -> int:
    from ..lint import lint_file  # the lowering stack imports shapely and triangle: only here
    from ..parse import attach_spans
    from ..lower import ROTATION_ORDERS, LoweringError, lower
    from ..lower.export import MESH_FORMATS, mesh_bytes, npz_bytes

    formats = [f.strip().lower() for f in args.format.split(",") if f.strip()]
    problems = [f"unknown format {f!r} (one of {', '.join(MESH_FORMATS)})" for f in formats if f not in MESH_FORMATS]
    if not formats:
        problems.append("--format names no mesh format")
    if not args.resolution > 0:
        problems.append("--resolution must be > 0")
    if args.rotation_order not in ROTATION_ORDERS:
        problems.append(f"--rotation-order must be one of {', '.join(ROTATION_ORDERS)}")
    files, missing = expand_inputs(args.inputs, ("*" + GSL_SUFFIX,))
    problems += missing
    stems = [_stem(f) for f in files]
    problems += [f"two inputs would both write {s}.*" for s in sorted({s for s in stems if stems.count(s) > 1})]
    for pr in problems:
        print(f"gslc lower: {pr}", file=sys.stderr)
    if problems:
        return 2

    out_dir = Path(args.output)
    rc, t0 = 0, time.perf_counter()
    totals = dict(garments=0, vertices=0, faces=0, failed=0)
    progress = Progress(len(files), name)
    for f, stem in zip(files, stems):
        progress.step(f.name)
        res = lint_file(f)
        diags = [d for d in res.diagnostics if d.severity is not Severity.INFO]
        mesh = None
        if res.garment is not None and not has_errors(diags):
            try:
                mesh = lower(res.garment, args.resolution, args.merged, args.rotation_order)
            except LoweringError as e:
                diags += [replace(d, file=res.parsed.filename) for d in attach_spans(res.parsed.text, e.diagnostics)]
        if diags:
            progress.close()
            emit(diags, "text", {res.parsed.filename: res.parsed.text}, sys.stderr)
        if mesh is None:
            totals["failed"] += 1
            rc = max(rc, 2 if any(d.code == "GSL006" for d in diags) else 1)
            continue
        comment = f"{f.name}, resolution {args.resolution:g} cm, rotation order {args.rotation_order}"
        outputs = {out_dir / f"{stem}.{fmt}": mesh_bytes(mesh, fmt, comment) for fmt in formats}
        outputs[out_dir / f"{stem}{SIDECAR_SUFFIX}"] = npz_bytes(
            mesh, source=f.name, rotation_order=args.rotation_order)
        try:
            for path, data in outputs.items():
                atomic_write_bytes(path, data)
        except OSError as e:
            progress.close()
            print(f"gslc lower: cannot write {e.filename or out_dir}: {e.strerror or e}", file=sys.stderr)
            return 2
        totals["garments"] += 1
        totals["vertices"] += mesh.n_vertices
        totals["faces"] += mesh.n_faces
    progress.close()
    if len(files) > 1:
        print(f"lower: {totals['garments']} garments, {totals['vertices']} vertices, {totals['faces']} faces; "
              f"{totals['failed']} failed; {time.perf_counter() - t0:.2f} s → {out_dir}", file=sys.stderr)
    return rc
