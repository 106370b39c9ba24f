"""Encode / decode throughput on the 164 shared GarmentCode specs (one core). Prints a table.
encode = spec dict → canonical GSL text; decode = GSL text → GarmentCode spec JSON text."""
from __future__ import annotations

import json

from _data import machine, rate, specs

from gslc import parse
from gslc.codec.garmentcode import encode, garment_to_spec
from gslc.document import print_gsl


def encode_text(spec) -> str:
    return print_gsl(encode(spec)[0])


def decode_text(text) -> str:
    return json.dumps(garment_to_spec(parse(text).garment))


def main():
    items = [s for _, s in specs()]
    texts = [encode_text(s) for s in items]
    rows = [("encode: spec → canonical GSL text", rate(encode_text, items)),
            ("  of which spec → quantized IR", rate(lambda s: encode(s), items)),
            ("decode: GSL text → spec JSON text", rate(decode_text, texts)),
            ("  of which GSL text → IR", rate(parse, texts))]
    print(f"{len(items)} shared GarmentCode specs; {machine()}, one core")
    print(f"{'':40} {'garments/s':>11}")
    for name, r in rows:
        print(f"{name:40} {r:11.0f}")


if __name__ == "__main__":
    main()
