"""The fast paths of the dataset builder's per-garment steps (issue 25) give what their plain
definitions give: compact_text's quote splitting = its character loop, count_tokens' string
methods = TOKEN_RE.findall, print_gsl's batched curve samples = geometry.samples per edge."""
from __future__ import annotations

import json

import numpy as np
from hypothesis import given, settings, strategies as st

from gslc import geometry
from gslc.codec.fidelity import TOKEN_RE, count_tokens
from gslc.document import _curve_samples, compact_by_characters, compact_text, print_gsl
from gslc.ir import Line
from gslc.testing import garments
from gslc.testing.hostile import hostile_documents

# characters that make or break the fast paths: quotes, backslashes, digits, dots, signs,
# punctuation, ASCII and Unicode whitespace, a non-ASCII digit, letters
TRICKY = st.text(st.sampled_from('"""\\0123456789..-{}[]:, \n\t\u00a0\u2003\x1c\u0663\u00e9ae'), max_size=80)


@given(st.one_of(TRICKY, hostile_documents(2)))
def test_compact_text_drops_exactly_the_whitespace_outside_strings(text):
    assert compact_text(text) == compact_by_characters(text)


@given(st.one_of(TRICKY, hostile_documents(2)))
def test_count_tokens_is_the_number_of_lexical_tokens(text):
    assert count_tokens(text) == len(TOKEN_RE.findall(text))


@settings(max_examples=25)
@given(garments(), st.sampled_from(("left side", 'a "quoted" label', "ünï 12.5 {x}", "tab\t", None)))
def test_printed_samples_are_geometry_samples_and_counts_hold_for_any_label(g, label):
    from dataclasses import replace

    if label is not None:  # labels with spaces, quotes, digits and punctuation inside strings
        g = replace(g, panels=tuple(replace(p, label=label) for p in g.panels))
    text = print_gsl(g)
    doc = json.loads(text)
    m = g.meta
    batched = iter(_curve_samples(g.panels, m))
    for p, pd in zip(g.panels, doc["panels"]):
        n = len(p.vertices)
        for i, (e, ed) in enumerate(zip(p.edges, pd["edges"])):
            if isinstance(e, Line):
                assert "samples" not in ed
                continue
            expected = geometry.samples(e, p.vertices[i], p.vertices[(i + 1) % n], m.samples) * m.scale
            assert next(batched).tobytes() == expected.tobytes()  # the same bits, not only the same text
            assert ed["samples"] == (np.round(expected, 2) + 0.0).tolist()
    assert compact_text(text) == compact_by_characters(text) == print_gsl(g, compact=True)
    assert count_tokens(text) == len(TOKEN_RE.findall(text))
