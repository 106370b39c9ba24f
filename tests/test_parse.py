"""The front end: canonical grammar, parser with spans, reader diagnostics, printer."""
from __future__ import annotations

import json
import random
import re

import pytest

from gslc import parse, print_gsl
from gslc.diagnostics import Severity
from gslc.document import compact_text
from gslc.grammar import canonical_parser

from conftest import assert_well_formed_diagnostics, example_paths

EXAMPLES = example_paths()


def codes(result):
    return [d.code for d in result.diagnostics]


@pytest.fixture(scope="module", params=[p.name for p in EXAMPLES])
def example_text(request):
    return (EXAMPLES[0].parent / request.param).read_text()


def test_examples_exist():
    assert len(EXAMPLES) >= 3


def test_canonical_grammar_parses_examples(example_text):
    tree = canonical_parser().parse(example_text)
    assert tree.data == "start"
    # the compact layout is the same language
    canonical_parser().parse(compact_text(example_text))


def test_canonical_grammar_rejects_non_canonical(example_text):
    import lark

    doc = json.loads(example_text)
    reordered = json.dumps({"panels": doc["panels"], "meta": doc["meta"], "stitches": doc["stitches"]})
    with pytest.raises(lark.exceptions.UnexpectedInput):
        canonical_parser().parse(reordered)
    three_decimals = re.sub(r'("translation": \[-?\d+\.\d\d)', r"\g<1>1", example_text, count=1)
    assert three_decimals != example_text
    with pytest.raises(lark.exceptions.UnexpectedInput):
        canonical_parser().parse(three_decimals)


def test_examples_are_clean_and_print_identically(example_text):
    r = parse(example_text)
    assert r.ok and r.diagnostics == []
    assert print_gsl(r.garment) == example_text
    assert parse(print_gsl(r.garment, compact=True)).garment == r.garment


def test_truncations_give_precise_syntax_errors(example_text):
    rng = random.Random(1)
    cuts = sorted(rng.sample(range(1, len(example_text) - 2), 60)) + [1, len(example_text) - 2]
    for cut in cuts:
        r = parse(example_text[:cut])
        assert r.garment is None
        d = r.diagnostics[0]
        assert d.code in ("GSL001", "GSL002"), (cut, d)
        assert d.span is not None and 0 <= d.span.start <= cut
        assert "expected" in d.message


def test_corruptions_never_raise(example_text):
    rng = random.Random(2)
    alphabet = '{}[]:,"-.0123456789aeflnrstu \n\\'
    for _ in range(150):
        chars = list(example_text)
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(chars))
            op = rng.random()
            if op < 0.4:
                chars[i] = rng.choice(alphabet)
            elif op < 0.7:
                del chars[i]
            else:
                chars.insert(i, rng.choice(alphabet))
        text = "".join(chars)
        assert_well_formed_diagnostics(parse(text), text)


def test_syntax_error_position_and_expectation():
    text = '{\n  "meta": {"version": "1.0",, "scale": 2.50}\n}'
    d = parse(text).diagnostics[0]
    assert (d.code, d.span.line, d.span.column) == ("GSL001", 2, 29)
    assert "expected" in d.message


def test_trailing_comma_help():
    d = parse('{"meta": {"scale": 2.5,}}').diagnostics[0]
    assert d.code == "GSL001" and "trailing comma" in d.help


def test_not_utf8_nan_duplicates_and_depth():
    assert codes(parse(b'{"meta": "\xff"}')) == ["GSL003"]
    assert codes(parse('{"meta": {"scale": NaN}}')) == ["GSL005"]
    r = parse('{"meta": {}, "meta": {}}')
    assert codes(r) == ["GSL004"] and r.diagnostics[0].span.line == 1
    assert parse("[" * 100000 + "]" * 100000).diagnostics[0].code in ("GSL007", "GSL102")


CURVED = [p.name for p in EXAMPLES if '"type": "cubic"' in p.read_text()]


@pytest.fixture(scope="module", params=CURVED)
def curved_text(request):
    return (EXAMPLES[0].parent / request.param).read_text()


def _first_curved(doc):
    for pi, p in enumerate(doc["panels"]):
        for ei, e in enumerate(p["edges"]):
            if e["type"] != "line":
                return pi, ei
    raise AssertionError("no curved edge")


def test_semantic_checks(curved_text):
    example_text = curved_text
    doc = json.loads(example_text)
    cases = []
    d = json.loads(example_text); d["meta"]["panel_count"] += 1; cases.append((d, "GSL201"))
    d = json.loads(example_text); d["panels"][0]["id"] = 7; cases.append((d, "GSL202"))
    d = json.loads(example_text); d["panels"][0]["edges"].pop(); cases.append((d, "GSL203"))
    d = json.loads(example_text); d["panels"][0]["edges"][0] = {"type": "line", "samples": [[0, 0]]}
    cases.append((d, "GSL204"))
    pi, ei = _first_curved(doc)
    d = json.loads(example_text); d["panels"][pi]["edges"][ei]["samples"].pop(); cases.append((d, "GSL205"))
    d = json.loads(example_text); d["stitches"][0]["to_panel_id"] = 99; cases.append((d, "GSL206"))
    d = json.loads(example_text); d["stitches"][0]["to_edge_index"] = 99; cases.append((d, "GSL206"))
    d = json.loads(example_text); d["panels"][0]["side"] = "front" if d["panels"][0]["side"] == "back" else "back"
    cases.append((d, "GSL207"))
    d = json.loads(example_text); d["panels"][0]["translation"][0] = 1.234; cases.append((d, "GSL301"))
    d = json.loads(example_text); d["panels"][0]["edges"][0]["type"] = "spline"; cases.append((d, "GSL105"))
    d = json.loads(example_text); del d["panels"][0]["vertices"]; cases.append((d, "GSL101"))
    d = json.loads(example_text); d["panels"][0]["rotation"] = "none"; cases.append((d, "GSL102"))
    d = json.loads(example_text); d["panels"][0]["colour"] = "red"; cases.append((d, "GSL103"))
    d = json.loads(example_text); d["panels"][0]["translation"].append(0); cases.append((d, "GSL104"))
    d = json.loads(example_text); d["meta"]["version"] = "9.9"; cases.append((d, "GSL107"))
    d = json.loads(example_text); d["stitches"].reverse(); cases.append((d, "GSL303"))
    d = json.loads(example_text); d["panels"].reverse(); cases.append((d, "GSL210"))
    d = json.loads(example_text); d["panels"][1]["name"] = d["panels"][0]["name"]; cases.append((d, "GSL211"))
    if len(d["stitches"]) > 1:
        d = json.loads(example_text)
        s0, s1 = d["stitches"][0], d["stitches"][1]
        s1["from_panel_id"], s1["from_edge_index"] = s0["from_panel_id"], s0["from_edge_index"]
        cases.append((d, "GSL213"))
    for d, code in cases:
        r = parse(json.dumps(d, indent=1))
        assert code in codes(r), (code, codes(r))
        diag = next(x for x in r.diagnostics if x.code == code)
        assert diag.span is not None and diag.span.line >= 1


def test_span_points_at_the_offending_value(example_text):
    d = json.loads(example_text)
    d["stitches"][0]["to_panel_id"] = 99
    text = json.dumps(d, indent=1)
    diag = next(x for x in parse(text).diagnostics if x.code == "GSL206")
    assert text[diag.span.start:diag.span.end] == "99"


def test_curve_parameters_recovered_from_samples(curved_text):
    example_text = curved_text
    d = json.loads(example_text)
    pi, ei = _first_curved(d)
    ref = parse(example_text).garment
    del d["panels"][pi]["edges"][ei]["params"]
    r = parse(json.dumps(d))
    assert "GSL209" in codes(r) and r.garment is not None
    name = d["panels"][pi]["name"]
    from gslc import geometry
    pa, pb = ref.panel(name), r.garment.panel(name)
    dev = geometry.max_deviation(pa.edges[ei], *pa.edge_endpoints(ei), pb.edges[ei], *pb.edge_endpoints(ei))
    assert dev < 0.05  # cm; samples are quantized to 0.004 cm


def test_samples_disagreeing_with_params_are_flagged(curved_text):
    example_text = curved_text
    d = json.loads(example_text)
    pi, ei = _first_curved(d)
    d["panels"][pi]["edges"][ei]["samples"][3][0] += 5.0
    assert "GSL208" in codes(parse(json.dumps(d)))


def test_other_spellings_parse_to_the_same_garment(example_text):
    ref = parse(example_text).garment
    doc = json.loads(example_text)
    shuffled = {"stitches": doc["stitches"], "panels": [dict(reversed(list(p.items()))) for p in doc["panels"]],
                "meta": doc["meta"]}
    r = parse(json.dumps(shuffled))
    assert r.garment == ref and not any(d.severity is Severity.ERROR for d in r.diagnostics)


def test_canonical_grammar_parses_every_encoded_shared_garment(all_specs):
    from gslc.codec.garmentcode import encode

    for name, spec in all_specs:
        canonical_parser().parse(print_gsl(encode(spec)[0]))


def test_canonical_grammar_has_no_lalr_conflicts(caplog):
    import logging

    import lark

    with caplog.at_level(logging.DEBUG, logger="lark"):
        lark.Lark(canonical_parser().source_grammar, parser="lalr", lexer="contextual", debug=True)
    assert not [r for r in caplog.records if "conflict" in r.getMessage().lower()]
