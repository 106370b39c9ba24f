"""Shared plumbing of the command modules: printing diagnostics, finding input files."""
from __future__ import annotations

import sys
from pathlib import Path

from .. import __version__
from ..diagnostics import Diagnostic
from ..report import format_json, format_sarif, format_text

FORMATS = ("text", "json", "sarif")


def emit(diags: list[Diagnostic], fmt: str, sources: dict[str | None, str] | None = None, stream=None) -> None:
    stream = stream or sys.stdout
    if fmt == "json":
        stream.write(format_json(diags))
    elif fmt == "sarif":
        stream.write(format_sarif(diags, __version__))
    else:
        color = stream.isatty()
        for d in diags:
            stream.write(format_text(d, (sources or {}).get(d.file), color) + "\n")


def expand_inputs(inputs: list[str], patterns: tuple[str, ...]) -> tuple[list[Path], list[str]]:
    """Files named directly, plus files matching `patterns` under named folders.
    Returns (files, problems) where problems name inputs that do not exist."""
    files, problems = [], []
    for s in inputs:
        p = Path(s)
        if p.is_dir():
            found = sorted({f for pat in patterns for f in p.rglob(pat) if f.is_file()})
            if not found:
                problems.append(f"{p}: no {' or '.join(patterns)} files in this folder")
            files.extend(found)
        elif p.exists():
            files.append(p)
        else:
            problems.append(f"{p}: no such file or folder")
    return files, problems


class Progress:
    """A one-line progress counter on stderr when it is a terminal."""

    def __init__(self, total: int, what: str):
        self.total, self.what, self.done = total, what, 0
        self.on = sys.stderr.isatty() and total > 1

    def step(self, name: str = "") -> None:
        self.done += 1
        if self.on:
            sys.stderr.write(f"\r{self.what} {self.done}/{self.total} {name[:40]:<40}")
            sys.stderr.flush()

    def close(self) -> None:
        if self.on:
            sys.stderr.write("\r" + " " * 70 + "\r")
