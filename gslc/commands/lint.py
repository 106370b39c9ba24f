"""`gslc lint`: diagnostics for GSL documents; `gslc lint --fix` repairs them in place."""
from __future__ import annotations

import sys

from ..diagnostics import Severity
from ..fileio import atomic_write_text
from ..lint import lint_file, lint_parsed, lint_text
from ._common import FORMATS, emit

HELP = {"lint": "check GSL documents and report diagnostics (--fix: repair them in place)"}


def add_arguments(name, p):
    p.add_argument("files", nargs="+", metavar="FILE", help="GSL documents ('-' reads stdin)")
    p.add_argument("--format", choices=FORMATS, default="text", help="output format (default: text)")
    p.add_argument("--passes", help="comma-separated passes to run (default: all; `gslc repair --list-passes`)")
    p.add_argument("--quiet", "-q", action="store_true", help="report errors only")
    p.add_argument("--stream", action="store_true",
                   help="read the input as it arrives and report each problem as soon as it is decidable "
                        "(stops at the first syntax error)")
    p.add_argument("--fix", action="store_true",
                   help="repair each file in place (atomically; '-': to stdout), report the changes and what is left")
    p.add_argument("--no-repair", action="store_true", help="with --fix: run no repair pass, only rewrite canonically")


def _fix(f: str, passes, sources: dict) -> list:
    """Repair one file; the diagnostics to report: the changes, then the lint of the result
    (or of the original when it cannot be repaired)."""
    from ..repair import repair_file, repair_text

    rep = repair_text(sys.stdin.buffer.read(), "<stdin>", passes) if f == "-" else repair_file(f, passes)
    if not rep.ok:
        res = lint_parsed(rep.parsed, passes)
        sources[res.parsed.filename] = res.parsed.text
        return res.diagnostics + [d for d in rep.remaining if d.severity is Severity.ERROR]
    if f == "-":
        sys.stdout.write(rep.text)
    elif rep.text != rep.parsed.text:
        atomic_write_text(f, rep.text)
    res = lint_text(rep.text, rep.parsed.filename, passes)
    sources[res.parsed.filename] = res.parsed.text
    return rep.changes + res.diagnostics


def run(name, args) -> int:
    from .repair import selected_passes

    passes = None
    if args.passes or args.no_repair:
        passes, problem = selected_passes("gslc lint", args)
        if problem:
            print(problem, file=sys.stderr)
            return 2
    if args.stream:
        from ..stream import lint_command
        return lint_command(args.files, args.format, passes, args.quiet)
    all_diags, sources, io_error = [], {}, False
    for f in args.files:
        if args.fix:
            diags = _fix(f, passes, sources)
        else:
            res = lint_text(sys.stdin.buffer.read(), "<stdin>", passes) if f == "-" else lint_file(f, passes)
            sources[res.parsed.filename] = res.parsed.text
            diags = res.diagnostics
        if args.quiet:
            diags = [d for d in diags if d.severity is Severity.ERROR]
        io_error |= any(d.code == "GSL006" for d in diags)
        all_diags.extend(diags)
    emit(all_diags, args.format, sources, sys.stderr if args.fix and "-" in args.files else None)
    if args.format == "text":
        n_err = sum(d.severity is Severity.ERROR for d in all_diags)
        n_warn = sum(d.severity is Severity.WARNING for d in all_diags)
        fixed = f", {sum(d.fix is not None and d.code.startswith('GSL6') for d in all_diags)} fix(es) applied" \
            if args.fix else ""
        print(f"{len(args.files)} file(s): {n_err} error(s), {n_warn} warning(s){fixed}", file=sys.stderr)
    if io_error:
        return 2
    return 1 if any(d.severity is Severity.ERROR for d in all_diags) else 0
