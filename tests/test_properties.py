"""Properties that hold for every garment and every input (hypothesis; profiles in conftest)."""
from __future__ import annotations

import hashlib
import json
import subprocess
import sys

import numpy as np
from hypothesis import given, strategies as st

from gslc import parse, print_gsl
from gslc.codec.garmentcode import encode, garment_to_spec
from gslc.diagnostics import CODES, Severity
from gslc.edit import curve, scale, spread
from gslc.format import format_source
from gslc.lint import lint_text
from gslc.testing import garments, mutated_documents

from conftest import ROOT, example_paths


@given(garments())
def test_parse_of_print_is_identity(g):
    text = print_gsl(g)
    r = parse(text)
    assert r.ok and r.diagnostics == [], [d.message for d in r.diagnostics]
    assert r.garment == g
    assert print_gsl(r.garment) == text  # deterministic
    assert parse(print_gsl(g, compact=True)).garment == g


@given(garments(), st.randoms(use_true_random=False))
def test_fmt_is_idempotent_and_accepts_any_spelling(g, rng):
    text = print_gsl(g)
    assert format_source(text).text == text
    doc = json.loads(text)

    def shuffle(x):
        if isinstance(x, dict):
            items = list(x.items())
            rng.shuffle(items)
            return {k: shuffle(v) for k, v in items}
        return [shuffle(v) for v in x] if isinstance(x, list) else x

    respelled = json.dumps(shuffle(doc), indent=rng.choice([None, 1, 4]))
    once = format_source(respelled).text
    assert once == text
    assert format_source(once).text == once


@given(garments())
def test_encode_decode_encode_is_a_fixed_point(g):
    spec = json.loads(json.dumps(garment_to_spec(g)))
    g1, diags = encode(spec, g.meta)
    assert not [d for d in diags if d.severity is Severity.ERROR]
    assert print_gsl(g1) == print_gsl(g)
    g2, _ = encode(garment_to_spec(g1), g.meta)
    assert print_gsl(g2) == print_gsl(g1)
    # decode(encode(spec)) within the quantization bound of the original spec
    for a, b in zip(g.panels, g1.panels):
        assert np.abs(a.vertices - b.vertices).max() <= 0.005 / g.meta.scale + 1e-9


@given(mutated_documents())
def test_lint_never_raises_on_mutated_documents(text):
    res = lint_text(text)
    for d in res.diagnostics:
        assert d.code in CODES
        if d.span is not None:
            assert 0 <= (d.span.start or 0) <= len(text)
    if res.garment is None:
        assert any(d.severity is Severity.ERROR for d in res.diagnostics)


@given(st.binary(max_size=2000))
def test_lint_never_raises_on_any_bytes(data):
    res = lint_text(data)
    assert all(d.code in CODES for d in res.diagnostics)
    assert res.garment is not None or res.diagnostics


@given(garments(max_panels=3), st.floats(0.7, 1.2), st.floats(0.5, 1.5), st.floats(0, 20))
def test_edits_keep_garments_valid(g, s, k, d):
    g2, _ = scale(g, s)
    if any(e.kind != "line" for p in g2.panels for e in p.edges):
        g2, _ = curve(g2, factor=k)
    g2, _ = spread(g2, d)
    from gslc.quantize import quantize

    res = lint_text(print_gsl(quantize(g2)))
    assert not res.has_errors, [x.message for x in res.diagnostics if x.severity is Severity.ERROR]


def test_printing_is_deterministic_across_processes():
    paths = [str(p) for p in example_paths()]
    code = ("import sys, hashlib, gslc; print([hashlib.sha256(gslc.print_gsl(gslc.read_file(p).garment)"
            ".encode()).hexdigest() for p in sys.argv[1:]])")
    outs = {subprocess.run([sys.executable, "-c", code, *paths], capture_output=True, text=True, cwd=ROOT,
                           env={"PYTHONHASHSEED": str(seed), "PATH": "/usr/bin"}).stdout for seed in (0, 1, 2)}
    assert len(outs) == 1
    here = [hashlib.sha256(open(p, "rb").read()).hexdigest() for p in paths]
    assert outs.pop().strip() == str(here)
