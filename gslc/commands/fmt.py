"""`gslc fmt`: rewrite GSL documents in canonical form."""
from __future__ import annotations

import sys

from ..diagnostics import Severity
from ..fileio import atomic_write_text
from ..format import format_source
from ._common import emit

HELP = {"fmt": "rewrite GSL documents in canonical form (in place, atomically)"}


def add_arguments(name, p):
    p.add_argument("files", nargs="+", metavar="FILE", help="GSL documents ('-': stdin to stdout)")
    p.add_argument("--check", action="store_true", help="change nothing; exit 1 if a file would change")
    p.add_argument("--compact", action="store_true", help="print the compact layout (no whitespace)")


def run(name, args) -> int:
    rc = 0
    for f in args.files:
        if f == "-":
            data = sys.stdin.buffer.read()
        else:
            try:
                with open(f, "rb") as fh:
                    data = fh.read()
            except OSError as e:
                print(f"{f}: error[GSL006]: cannot read: {e.strerror}", file=sys.stderr)
                rc = max(rc, 2)
                continue
        res = format_source(data, "<stdin>" if f == "-" else f, compact=args.compact)
        if res.text is None:
            emit([d for d in res.diagnostics if d.severity is Severity.ERROR], "text",
                 {res.filename: res.source}, sys.stderr)
            rc = max(rc, 1)
            continue
        changed = res.text != res.source
        if args.check:
            if changed:
                print(f"would reformat {f}")
                rc = max(rc, 1)
        elif f == "-":
            sys.stdout.write(res.text)
        elif changed:
            atomic_write_text(f, res.text)
            print(f"reformatted {f}", file=sys.stderr)
    return rc
