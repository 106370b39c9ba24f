"""`gslc repair`: deterministic repair of GSL documents → canonical text."""
from __future__ import annotations

import sys
from pathlib import Path

from ..diagnostics import Severity
from ..fileio import atomic_write_text
from ..repair import RepairResult, repair_file, repair_text
from ._common import FORMATS, Progress, emit, expand_inputs

HELP = {"repair": "repair GSL documents (rule-based, deterministic) and write their canonical text"}
GSL_PATTERNS = ("*.gsl.json",)


def add_pass_arguments(p) -> None:
    p.add_argument("--passes", help="comma-separated passes to run, repair and analysis (default: all; "
                                    "`gslc repair --list-passes` lists them)")
    p.add_argument("--no-repair", action="store_true", help="run no repair pass (analysis only)")


def selected_passes(prog: str, args) -> tuple[list[str] | None, str | None]:
    """(pass names, error message) from --passes / --no-repair."""
    from ..passes import select

    names = args.passes.split(",") if args.passes else None
    try:
        chosen = select(names, include_repair=not args.no_repair)
    except KeyError as e:
        known = ", ".join(p.name for p in select())
        return None, f"{prog}: unknown pass {e} (passes: {known})"
    return [p.name for p in chosen], None


def list_passes() -> str:
    from ..passes import select

    return "".join(f"{p.name:<22} {p.kind:<8} {p.summary}\n" for p in select())


def add_arguments(name, p):
    p.add_argument("inputs", nargs="*", metavar="INPUT", help="GSL documents or folders of *.gsl.json ('-': stdin)")
    p.add_argument("-o", "--output", help="output file (one input) or folder; default: stdout for one input")
    p.add_argument("--format", choices=FORMATS, default="text", help="format of the change report on stderr")
    p.add_argument("--quiet", "-q", action="store_true", help="report only what could not be repaired")
    p.add_argument("--list-passes", action="store_true", help="list the passes in registry order and exit")
    add_pass_arguments(p)


def failure_diagnostics(res: RepairResult):
    """The errors that stop a document from being repaired."""
    if res.garment is None:
        return [d for d in res.parsed.diagnostics if d.severity is Severity.ERROR]
    return [d for d in res.remaining if d.severity is Severity.ERROR]


def run(name, args) -> int:
    if args.list_passes:
        sys.stdout.write(list_passes())
        return 0
    if not args.inputs:
        print("gslc repair: give at least one INPUT", file=sys.stderr)
        return 2
    names, problem = selected_passes("gslc repair", args)
    if problem:
        print(problem, file=sys.stderr)
        return 2
    stdin = args.inputs == ["-"]
    files, problems = ([], []) if stdin else expand_inputs(args.inputs, GSL_PATTERNS)
    for pr in problems:
        print(f"gslc repair: {pr}", file=sys.stderr)
    if problems:
        return 2
    n_inputs = 1 if stdin else len(files)
    if n_inputs > 1 and args.output is None:
        print("gslc repair: several inputs need -o FOLDER", file=sys.stderr)
        return 2
    out = Path(args.output) if args.output else None
    to_file = out is not None and n_inputs == 1 and out.suffix == ".json" and not out.is_dir()
    rc, counts = 0, dict(repaired=0, unchanged=0, failed=0, changes=0)
    progress = Progress(n_inputs, "repair")
    for f in ["-"] if stdin else files:
        res = repair_text(sys.stdin.buffer.read(), "<stdin>", names) if stdin else repair_file(f, names)
        progress.step(str(f))
        report = [] if args.quiet else list(res.changes)
        if not res.ok:
            report += failure_diagnostics(res)
        if report:
            progress.close()
            emit(report, args.format, {res.parsed.filename: res.parsed.text}, sys.stderr)
        if not res.ok:
            counts["failed"] += 1
            rc = max(rc, 2 if any(d.code == "GSL006" for d in res.parsed.diagnostics) else 1)
            continue
        counts["changes"] += len(res.changes)
        counts["repaired" if res.text != res.parsed.text else "unchanged"] += 1
        if out is None:
            sys.stdout.write(res.text)
        else:
            atomic_write_text(out if to_file else out / Path(f).name, res.text)
    progress.close()
    print(f"repair: {n_inputs} file(s): {counts['repaired']} rewritten ({counts['changes']} change(s)), "
          f"{counts['unchanged']} unchanged, {counts['failed']} not repairable"
          + (f" → {out}" if out is not None else ""), file=sys.stderr)
    return rc
