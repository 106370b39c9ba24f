"""Fidelity of GarmentCode → GSL → GarmentCode: how far the decoded spec is from the original."""
from __future__ import annotations

import json
import re
from collections import Counter
from dataclasses import asdict, dataclass

import numpy as np

from .. import geometry
from ..document import print_gsl
from ..parse import parse
from .garmentcode import encode, garment_to_spec, spec_to_garment


@dataclass
class Fidelity:
    name: str
    panels: int
    stitches: int
    vertex_max_mm: float
    vertex_mean_mm: float
    curve_max_mm: float  # Hausdorff distance between original and decoded curves
    control_max_mm: float  # Bézier control points
    translation_max_mm: float
    rotation_max_deg: float
    stitches_equal: bool
    types_equal: bool
    labels_equal: bool
    characters: int
    tokens: int  # lexical tokens (strings, numbers, punctuation): a BPE-free size estimate

    def ok(self) -> bool:
        return self.stitches_equal and self.types_equal and self.labels_equal


TOKEN_RE = re.compile(r'"(?:[^"\\]|\\.)*"|-?\d+(?:\.\d+)?|[{}\[\]:,]')
# outside strings, for counting TOKEN_RE's numbers in ASCII text: digits -> "d", "." kept, the rest a space
_NUMBER_CHARS = str.maketrans({chr(c): "d" if chr(c).isdigit() else chr(c) if chr(c) == "." else " " for c in range(128)})
_MAPPED_NUMBER = re.compile(r"d+(?:\.d+)?")


def count_tokens(text: str) -> int:
    """len(TOKEN_RE.findall(text)); for text without escapes whose strings all close and whose
    rest is ASCII (any GSL document gslc prints, unless a name needs an escape) counted ~5x
    faster with C-speed string methods: one token per string, per punctuation mark outside
    strings, and per number there (TOKEN_RE's numbers of each distinct digit/dot word, once)."""
    if "\\" not in text:
        parts = text.split('"')
        outside = " ".join(parts[::2])  # (a space keeps the tokens on either side of a string apart)
        if len(parts) % 2 and outside.isascii():
            words = Counter(outside.translate(_NUMBER_CHARS).split())
            numbers = sum(n * len(_MAPPED_NUMBER.findall(w)) for w, n in words.items())
            return len(parts) // 2 + numbers + sum(map(outside.count, "{}[]:,"))
    return len(TOKEN_RE.findall(text))


def _stitch_set(g):
    return {(frozenset([(s.a.panel, s.a.edge), (s.b.panel, s.b.edge)]), s.right_wrong) for s in g.stitches}


def roundtrip(spec: dict, name: str = "") -> Fidelity:
    """encode → canonical text → parse → decode, compared with the exact original (cm → mm)."""
    orig, _ = spec_to_garment(spec)
    enc, _ = encode(spec)
    text = print_gsl(enc)
    back_spec = garment_to_spec(parse(text).garment)
    back, _ = spec_to_garment(json.loads(json.dumps(back_spec)))
    vmax = vsum = vcount = cmax = ctrl = tmax = rmax = 0.0
    types = labels = True
    for a in orig.panels:
        b = back.panel(a.name)
        dv = np.abs(a.vertices - b.vertices)
        vmax = max(vmax, float(dv.max()))
        vsum += float(dv.sum())
        vcount += dv.size
        tmax = max(tmax, float(np.abs(np.subtract(a.placement.translation, b.placement.translation)).max()))
        dr = (np.subtract(a.placement.rotation, b.placement.rotation) + 180) % 360 - 180
        rmax = max(rmax, float(np.abs(dr).max()))
        labels &= a.label == b.label
        for i, (ea, eb) in enumerate(zip(a.edges, b.edges)):
            types &= ea.kind == eb.kind
            labels &= ea.label == eb.label
            a0, a1 = a.edge_endpoints(i)
            b0, b1 = b.edge_endpoints(i)
            if ea.kind != "line":
                cmax = max(cmax, geometry.max_deviation(ea, a0, a1, eb, b0, b1))
            if ea.kind in ("quadratic", "cubic") and ea.kind == eb.kind:
                ctrl = max(ctrl, float(np.abs(geometry.control_points(ea, a0, a1) -
                                              geometry.control_points(eb, b0, b1)).max()))
    return Fidelity(name, len(orig.panels), len(orig.stitches), vmax * 10, vsum / max(vcount, 1) * 10,
                    cmax * 10, ctrl * 10, tmax * 10, rmax, _stitch_set(orig) == _stitch_set(back),
                    types, labels, len(text), count_tokens(text))


def as_row(f: Fidelity) -> dict:
    return asdict(f)
