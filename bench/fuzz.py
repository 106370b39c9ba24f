"""Fuzz every text entry point with mutated documents (the gslc.testing mutation operators,
seeded): lint (parse + reader + analysis passes), fmt and the streaming validator. Any
exception is a failure; the failing inputs are written to bench/fuzz-failures/. Prints a table.

    python bench/fuzz.py [N=100000] [SEED=0]
"""
from __future__ import annotations

import collections
import random
import sys
import time
import traceback
from pathlib import Path

from _data import gsl_texts, machine

from gslc.format import format_source
from gslc.lint import lint_text
from gslc.testing import MUTATIONS, mutate


def entry_points():
    eps = [("lint", lint_text), ("fmt", format_source)]
    try:
        from gslc.stream import StreamValidator
    except ImportError:
        return eps

    def stream(text):
        v = StreamValidator()
        for i in range(0, len(text), 37):
            v.feed(text[i:i + 37])
        v.finish()

    return eps + [("stream", stream)]


def main(n: int = 100_000, seed: int = 0):
    bases = [t for _, t in gsl_texts()]
    rng = random.Random(seed)
    eps = entry_points()
    out = Path(__file__).parent / "fuzz-failures"
    failures, codes = collections.Counter(), collections.Counter()
    t0 = time.perf_counter()
    for i in range(n):
        text = mutate(rng.choice(bases), rng)
        name, fn = eps[i % len(eps)]
        try:
            res = fn(text)
            for d in getattr(res, "diagnostics", []):
                codes[d.code] += 1
        except Exception:  # a crash is what the fuzzer looks for
            failures[name] += 1
            out.mkdir(exist_ok=True)
            (out / f"{name}-{i}.txt").write_text(text)
            (out / f"{name}-{i}.trace").write_text(traceback.format_exc())
        if (i + 1) % 10000 == 0:
            print(f"  {i + 1} inputs, {sum(failures.values())} failures, {time.perf_counter() - t0:.0f} s", flush=True)
    dt = time.perf_counter() - t0
    print(f"\n{n} mutated documents (seed {seed}; operators: {', '.join(m.__name__ for m in MUTATIONS)}); {machine()}")
    print(f"| entry point | inputs | exceptions |\n|---|---|---|")
    for name, _ in eps:
        print(f"| {name} | {sum(1 for i in range(n) if i % len(eps) == [e for e, _ in eps].index(name))} | "
              f"{failures[name]} |")
    print(f"\n{dt:.0f} s ({n / dt:.0f} inputs/s); most frequent codes: "
          + ", ".join(f"{c} {k}" for c, k in codes.most_common(12)))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(*(int(a) for a in sys.argv[1:])))
