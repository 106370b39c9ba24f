"""Parsing throughput: GSL text → IR (with and without spans) beside json.loads on the same
bytes, on the canonical texts of the 164 shared GarmentCode garments. Prints a table."""
from __future__ import annotations

import statistics

from _data import gsl_texts, machine, rate

import json

from gslc import parse
from gslc.grammar import canonical_parser, span_tree
from gslc.lint import lint_text


def main():
    docs = [t for _, t in gsl_texts()]
    mb = sum(len(t.encode()) for t in docs) / 1e6
    n = len(docs)
    median_kb = statistics.median(len(t) for t in docs) / 1e3
    # a broken copy of each document: lint then needs the spans (one Lark parse each)
    broken = [t.replace('"from_panel_id": 1,', '"from_panel_id": 999,', 1) for t in docs]
    rows = [
        ("json.loads (reference)", rate(json.loads, docs)),
        ("gslc.parse: text → IR (json fast path)", rate(parse, docs)),
        ("gslc lint (parse + analysis passes), clean input", rate(lint_text, docs, 2)),
        ("gslc lint with spans (input with a diagnostic)", rate(lint_text, broken, 1)),
        ("Lark canonical grammar gsl.lark (LALR, tree)", rate(canonical_parser().parse, docs, 1)),
        ("Lark JSON grammar with positions (span tree)", rate(span_tree, docs, 1)),
    ]
    print(f"{n} canonical GSL documents, {mb:.2f} MB, median {median_kb:.1f} KB; {machine()}, one core")
    print(f"{'':52} {'docs/s':>9} {'MB/s':>7}")
    for name, r in rows:
        print(f"{name:52} {r:9.0f} {r * mb / n:7.2f}")


if __name__ == "__main__":
    main()
