"""`gslc conformance DIR`: run a conformance corpus (valid/ and invalid/ with sidecars)."""
from __future__ import annotations

import sys
from pathlib import Path

from ..conformance import run as run_corpus

HELP = {"conformance": "run a conformance corpus: DIR/valid/*.gsl.json, DIR/invalid/*.gsl.json + .expected.json"}


def add_arguments(name, p):
    p.add_argument("dir", help="corpus folder (e.g. tests/conformance)")
    p.add_argument("--verbose", "-v", action="store_true", help="print every case, not only failures")


def run(name, args) -> int:
    root = Path(args.dir)
    if not (root / "valid").is_dir() and not (root / "invalid").is_dir():
        print(f"gslc conformance: {root} has no valid/ or invalid/ folder", file=sys.stderr)
        return 2
    results = run_corpus(root)
    for r in results:
        if args.verbose or not r.ok:
            mark = "ok  " if r.ok else "FAIL"
            print(f"{mark} {r.path.relative_to(root)}: expected {r.expected or 'no diagnostics'}, got {r.got or 'none'}"
                  + (f"  ({r.description})" if r.description else ""))
    failed = sum(not r.ok for r in results)
    print(f"{len(results) - failed} passed, {failed} failed")
    return 1 if failed else 0
