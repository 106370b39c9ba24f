"""Benchmark inputs: the shared GarmentCode specs and their canonical GSL texts."""
from __future__ import annotations

import json
import platform
import sys
import time
from pathlib import Path

SHARED = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "garmentcode"


def spec_paths() -> list[Path]:
    paths = sorted(SHARED.glob("sampled/*/*_specification.json")) + sorted(SHARED.glob("patterns/*_specification.json"))
    if not paths:
        sys.exit(f"no specs under {SHARED}: the benchmarks read ../shared/data/garmentcode")
    return paths


def specs() -> list[tuple[str, dict]]:
    return [(p.name.removesuffix("_specification.json"), json.loads(p.read_text())) for p in spec_paths()]


def load_garments(paths: list[str], limit: int | None = None, only: list[str] | None = None):
    """(name, Garment or Exception) pairs: of the GSL documents in `paths` (files or folders,
    each folder's in name order), or without paths of the shared specs; with `only`, just those
    of these names."""
    out = []
    if paths:
        from gslc.parse import read_file

        files = []
        for p in map(Path, paths):
            files += sorted(p.glob("*.gsl.json")) if p.is_dir() else [p]
        files = [f for f in files if not only or f.name.removesuffix(".gsl.json") in only]
        if not files:
            sys.exit(f"no GSL documents{' of those names' if only else ''} in {' '.join(paths)}")
        for f in files[:limit]:
            res = read_file(f)
            out.append((f.name.removesuffix(".gsl.json"), res.garment if res.garment is not None
                        else ValueError("; ".join(d.message for d in res.diagnostics[:3]))))
        return out
    from gslc.codec.garmentcode import encode

    paths_ = [p for p in spec_paths() if not only or p.name.removesuffix("_specification.json") in only]
    if not paths_:
        sys.exit(f"no specs under {SHARED}: pass --garments")
    for p in paths_[:limit]:
        g, diags = encode(json.loads(p.read_text()))
        out.append((p.name.removesuffix("_specification.json"), g if g is not None else ValueError(str(diags[:1]))))
    return out


def gsl_texts() -> list[tuple[str, str]]:
    from gslc.codec.garmentcode import encode
    from gslc.document import print_gsl

    return [(name, print_gsl(encode(spec)[0])) for name, spec in specs()]


def machine() -> str:
    import os

    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"


def rate(fn, items, repeat: int = 3) -> float:
    """Best-of-`repeat` items per second of fn over all items."""
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        for x in items:
            fn(x)
        best = min(best, time.perf_counter() - t)
    return len(items) / best
