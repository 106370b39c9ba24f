"""`gslc lint`: diagnostics for GSL documents."""
from __future__ import annotations

import sys

from ..diagnostics import Severity
from ..lint import lint_file, lint_text
from ._common import FORMATS, emit

HELP = {"lint": "check GSL documents and report diagnostics"}


def add_arguments(name, p):
    p.add_argument("files", nargs="+", metavar="FILE", help="GSL documents ('-' reads stdin)")
    p.add_argument("--format", choices=FORMATS, default="text", help="output format (default: text)")
    p.add_argument("--passes", help="comma-separated analysis passes to run (default: all)")
    p.add_argument("--quiet", "-q", action="store_true", help="report errors only")
    p.add_argument("--stream", action="store_true",
                   help="read the input as it arrives and report each problem as soon as it is decidable "
                        "(stops at the first syntax error)")


def run(name, args) -> int:
    passes = args.passes.split(",") if args.passes else None
    if passes is not None:
        from ..passes import select
        try:
            select(passes)
        except KeyError as e:
            print(f"gslc lint: unknown pass {e}", file=sys.stderr)
            return 2
    if args.stream:
        from ..stream import lint_command
        return lint_command(args.files, args.format, passes, args.quiet)
    all_diags, sources, io_error = [], {}, False
    for f in args.files:
        res = lint_text(sys.stdin.buffer.read(), "<stdin>", passes) if f == "-" else lint_file(f, passes)
        sources[res.parsed.filename] = res.parsed.text
        diags = res.diagnostics
        if args.quiet:
            diags = [d for d in diags if d.severity is Severity.ERROR]
        io_error |= any(d.code == "GSL006" for d in diags)
        all_diags.extend(diags)
    emit(all_diags, args.format, sources)
    if args.format == "text":
        n_err = sum(d.severity is Severity.ERROR for d in all_diags)
        n_warn = sum(d.severity is Severity.WARNING for d in all_diags)
        print(f"{len(args.files)} file(s): {n_err} error(s), {n_warn} warning(s)", file=sys.stderr)
    if io_error:
        return 2
    return 1 if any(d.severity is Severity.ERROR for d in all_diags) else 0
