"""The conformance corpus (tests/conformance), one test per document, and its runner."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from gslc.conformance import cases, reported_codes

from conftest import ROOT

CORPUS = ROOT / "tests" / "conformance"
CASES = cases(CORPUS)


def test_corpus_is_complete():
    assert sum(1 for _, e, _ in CASES if e == []) >= 8
    assert sum(1 for _, e, _ in CASES if e) >= 25
    assert all(e is not None for _, e, _ in CASES), "an invalid document without its .expected.json"


@pytest.mark.parametrize("path,expected,what", CASES, ids=[f"{p.parent.name}/{p.name}" for p, _, _ in CASES])
def test_case(path: Path, expected, what):
    assert reported_codes(path) == sorted(expected), what


def test_cli_runner():
    r = subprocess.run([sys.executable, "-m", "gslc.cli", "conformance", str(CORPUS)], capture_output=True, text=True,
                       cwd=ROOT)
    assert r.stdout.strip().endswith(f"{len(CASES)} passed, 0 failed"), r.stdout[-2000:]
    assert r.returncode == 0
