"""Do the encoder and the canonical printer give the same bytes as at another commit? For
performance work on gslc/codec/garmentcode.py and gslc/document.py, whose output must not move.

    python bench/codec_identity.py inputs CASES.pkl [--garments 300 --hostile 3000]
    git archive REV gslc | tar -x -C OLD                        # the reference tree (read-only use)
    PYTHONPATH=OLD python bench/codec_identity.py outputs CASES.pkl OLD.pkl
    python bench/codec_identity.py outputs CASES.pkl NEW.pkl
    python bench/codec_identity.py compare OLD.pkl NEW.pkl       # exit 1 on any difference

The cases: the shared specs (encoded; their exact IR printed unquantized too), the same specs
re-chained (edges listed backwards, every second one reversed), with absolute curvature and with
labels holding spaces, escapes and non-ASCII text, hypothesis garments (gslc.testing.garments,
derandomized), hostile specification texts (gslc.testing.hostile) for the encoder, and hostile
and mutated document texts for compact_text. Outputs: canonical and compact text, compact_text of
each text, the encoder's garment as text and its diagnostics (repr, every field).
"""
from __future__ import annotations

import argparse
import copy
import json
import pickle
import random
import sys
from pathlib import Path

from _data import spec_paths

LABELS = ("left side", "tab\there", 'quote " and \\ backslash', "ünïcödé\u00a0nbsp", "\u2003em space", "line\nbreak")


def _variants(spec: dict, rng: random.Random) -> list[dict]:
    """The spec re-chained, with absolute curvature, and with awkward labels."""
    out = []
    rechained = copy.deepcopy(spec)
    for pv in rechained["pattern"]["panels"].values():
        edges = pv["edges"][::-1]
        for k, e in enumerate(edges):
            if k % 2:
                e["endpoints"] = e["endpoints"][::-1]
        pv["edges"] = edges
    out.append(rechained)
    absolute = copy.deepcopy(spec)
    absolute.setdefault("properties", {})["curvature_coords"] = "absolute"
    out.append(absolute)
    labelled = copy.deepcopy(spec)
    for pv in labelled["pattern"]["panels"].values():
        pv["label"] = rng.choice(LABELS)
        for e in pv["edges"]:
            if rng.random() < 0.3:
                e["label"] = rng.choice(LABELS)
    out.append(labelled)
    return out


def make_inputs(n_garments: int, n_hostile: int) -> dict:
    from hypothesis import given, settings, strategies as st

    from gslc.codec.garmentcode import spec_to_garment
    from gslc.testing import garments, mutated_documents
    from gslc.testing.hostile import hostile_documents, hostile_specs

    rng = random.Random(25)
    specs = [json.loads(p.read_text()) for p in spec_paths()]
    spec_texts = [json.dumps(s) for s in specs]
    spec_texts += [json.dumps(v) for s in specs for v in _variants(s, rng)]
    exact = [g for g in (spec_to_garment(s)[0] for s in specs) if g is not None]

    def draw(strategy, n):
        found = []

        @settings(max_examples=n, database=None, derandomize=True, deadline=None, suppress_health_check=list(__import__("hypothesis").HealthCheck))
        @given(strategy)
        def collect(x):
            found.append(x)
        collect()
        return found

    gs = draw(garments(), n_garments)
    hostile = draw(hostile_specs(), n_hostile)
    texts = draw(hostile_documents(), n_hostile // 3) + draw(mutated_documents(), n_hostile // 3)
    texts += ['"unterminated \\', 'a "b\\" c" d\t\ne', '"\\', " \u2028 \x1c\x1f\x85 x \u3000 ", ""]
    return dict(garments=exact + gs, specs=spec_texts + hostile, texts=texts)


def outputs(cases: dict) -> dict:
    from gslc.codec.garmentcode import encode, load_spec
    from gslc.document import compact_text, print_gsl

    printed = []
    for g in cases["garments"]:
        text = print_gsl(g)
        printed.append((text, print_gsl(g, compact=True), compact_text(text)))
    encoded = []
    for s in cases["specs"]:
        spec, diags = load_spec(s)
        if spec is None:
            encoded.append((None, repr(diags)))
            continue
        g, d = encode(spec)
        text = print_gsl(g) if g is not None else None
        encoded.append((text, compact_text(text) if text else None, repr(d)))
    return dict(printed=printed, encoded=encoded, compacted=[compact_text(t) for t in cases["texts"]])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("inputs")
    a.add_argument("cases", type=Path)
    a.add_argument("--garments", type=int, default=300)
    a.add_argument("--hostile", type=int, default=3000)
    b = sub.add_parser("outputs")
    b.add_argument("cases", type=Path)
    b.add_argument("out", type=Path)
    c = sub.add_parser("compare")
    c.add_argument("old", type=Path)
    c.add_argument("new", type=Path)
    args = ap.parse_args()
    if args.cmd == "inputs":
        cases = make_inputs(args.garments, args.hostile)
        args.cases.write_bytes(pickle.dumps(cases))
        print({k: len(v) for k, v in cases.items()})
    elif args.cmd == "outputs":
        import gslc

        print(f"gslc from {Path(gslc.__file__).parent}")
        args.out.write_bytes(pickle.dumps(outputs(pickle.loads(args.cases.read_bytes()))))
    else:
        old, new = (pickle.loads(p.read_bytes()) for p in (args.old, args.new))
        bad = 0
        for key in old:
            diffs = [i for i, (x, y) in enumerate(zip(old[key], new[key])) if x != y]
            diffs += list(range(min(len(old[key]), len(new[key])), max(len(old[key]), len(new[key]))))
            print(f"{key}: {len(old[key])} cases, {len(diffs)} differ {diffs[:10]}")
            bad += len(diffs)
        sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
