"""Hypothesis strategies for GSL, importable by other projects.

- `garments()`: valid IR garments — star-shaped simple panels, all four edge types with
  in-range parameters, connected by stitches (extra ones between edges of similar length),
  front/back placements.
- `documents()`: canonical GSL texts of such garments.
- `mutated_documents()`: byte-level and structural mutations of valid documents, for fuzzing
  every entry point. The mutation operators (`MUTATIONS`) take a `random.Random`, so the same
  operators drive seeded fuzz loops outside hypothesis (bench/fuzz.py).
"""
from __future__ import annotations

import json
import math
import random

import numpy as np
import shapely
from hypothesis import assume
from hypothesis import strategies as st

from .. import geometry
from ..document import print_gsl
from ..ir import Arc, Cubic, EdgeRef, Garment, Line, Meta, Panel, Placement, Quadratic, Stitch
from ..passes.stitch_geometry import collapsed_edges
from ..quantize import quantize

NAMES = ("back", "belt", "collar", "cuff", "front", "hood", "leg", "pocket", "skirt", "sleeve", "torso", "yoke")


@st.composite
def edges(draw, p0, p1):
    kind = draw(st.sampled_from(("line", "line", "quadratic", "cubic", "circle")))
    label = draw(st.sampled_from((None, None, None, "lower_interface", "left_collar")))
    bulge = st.floats(0.02, 0.2)
    sign = draw(st.sampled_from((-1.0, 1.0)))
    if kind == "quadratic":
        return Quadratic((draw(st.floats(0.25, 0.75)), sign * draw(bulge)), label)
    if kind == "cubic":
        return Cubic((draw(st.floats(0.15, 0.45)), sign * draw(bulge)),
                     (draw(st.floats(0.55, 0.85)), sign * draw(bulge)), label)
    if kind == "circle":
        return Arc(draw(st.floats(0.03, 0.2)), False, draw(st.booleans()), label)
    return Line(label)


def _is_simple(p: Panel) -> bool:
    poly = shapely.Polygon(geometry.panel_outline(p, 24))
    return poly.is_valid and poly.area > 50.0  # cm²: real panels are far larger than the 1 cm² limit


@st.composite
def panels(draw, name: str):
    """A star-shaped simple panel (vertex angles sorted around a centre), 10–60 cm across."""
    n = draw(st.integers(3, 9))
    angles = sorted(draw(st.lists(st.floats(0, 2 * math.pi, exclude_max=True), min_size=n, max_size=n,
                                  unique_by=lambda a: round(a, 2))))
    assume(all(b - a > 0.3 for a, b in zip(angles, angles[1:] + [angles[0] + 2 * math.pi])))
    radius = draw(st.floats(8, 30))
    radii = [radius * draw(st.floats(0.6, 1.0)) for _ in range(n)]
    verts = np.array([[r * math.cos(a), r * math.sin(a)] for r, a in zip(radii, angles)]) + radius
    es = tuple(draw(edges(verts[i], verts[(i + 1) % n])) for i in range(n))
    side = draw(st.sampled_from((1.0, -1.0)))
    t = (draw(st.floats(-30, 30)), draw(st.floats(40, 150)), side * draw(st.floats(5, 30)))
    rot = (0.0, 0.0, draw(st.sampled_from((0.0, 0.0, 45.0, -45.0))))
    if side < 0:  # back panels run clockwise (their outward normal is −z): mirror in x
        verts[:, 0] = 2 * radius - verts[:, 0]
    label = draw(st.sampled_from((None, "body", "leg", "arm")))
    p = Panel(name, verts, es, Placement(t, rot), label)
    assume(_is_simple(p))
    return p


@st.composite
def garments(draw, max_panels: int = 5):
    k = draw(st.integers(1, max_panels))
    names = draw(st.lists(st.sampled_from(NAMES), min_size=k, max_size=k, unique=True))
    ps = [draw(panels(f"{n}_{i}")) for i, n in enumerate(names)]
    meta = Meta(scale=draw(st.sampled_from((2.5, 1.0, 4.0))), samples=draw(st.integers(3, 10)))
    # a connected garment: every panel after the first is stitched to an earlier one by the
    # pair of free edges closest in length; then extra stitches between edges of similar length
    # (within 10%) of different panels (darts need a real pattern's orientation); each edge in
    # at most one stitch
    ends = [(p.name, i, geometry.length(e, *p.edge_endpoints(i))) for p in ps for i, e in enumerate(p.edges)]
    used, stitches = set(), []

    def stitch(a, b):
        used.update((a[:2], b[:2]))
        stitches.append(Stitch(EdgeRef(*a[:2]), EdgeRef(*b[:2]), draw(st.booleans())))

    for k in range(1, len(ps)):
        earlier = {p.name for p in ps[:k]}
        mine = [e for e in ends if e[0] == ps[k].name and e[:2] not in used]
        theirs = [e for e in ends if e[0] in earlier and e[:2] not in used]
        a, b = min(((a, b) for a in mine for b in theirs), key=lambda ab: abs(ab[0][2] - ab[1][2]))
        stitch(a, b)
    for _ in range(draw(st.integers(0, 4))):
        a = draw(st.sampled_from(ends))
        partners = [b for b in ends if b[0] != a[0] and abs(b[2] - a[2]) <= 0.1 * max(a[2], b[2])
                    and b[:2] not in used and a[:2] not in used]
        if partners:
            stitch(a, draw(st.sampled_from(partners)))
    g = quantize(Garment(tuple(ps), tuple(stitches), meta))
    assume(all(_is_simple(p) for p in g.panels) and not collapsed_edges(g))
    return g


def documents(max_panels: int = 5):
    return garments(max_panels).map(print_gsl)


# ------------------------------------------------------------------------------ mutations

def truncate(text: str, rng: random.Random) -> str:
    return text[: rng.randrange(len(text))]


def delete_span(text: str, rng: random.Random) -> str:
    i = rng.randrange(len(text))
    return text[:i] + text[i + rng.randint(1, 20):]


def duplicate_span(text: str, rng: random.Random) -> str:
    i = rng.randrange(len(text))
    j = min(len(text), i + rng.randint(1, 40))
    return text[:j] + text[i:j] + text[j:]


def change_digit(text: str, rng: random.Random) -> str:
    pos = [i for i, c in enumerate(text) if c.isdigit()]
    if not pos:
        return text
    i = rng.choice(pos)
    return text[:i] + rng.choice("0123456789-.e") + text[i + 1:]


def flip_byte(text: str, rng: random.Random) -> str:
    i = rng.randrange(len(text))
    return text[:i] + chr(rng.choice([0, 7, 34, 44, 58, 91, 92, 93, 123, 125, 233, 0x2028, 0x1F600])) + text[i + 1:]


def _walk(doc, rng: random.Random):
    """A random (container, key) inside a JSON value."""
    node, parent, key = doc, None, None
    for _ in range(rng.randint(1, 6)):
        if isinstance(node, dict) and node:
            parent, key = node, rng.choice(list(node))
        elif isinstance(node, list) and node:
            parent, key = node, rng.randrange(len(node))
        else:
            break
        node = parent[key]
    return parent, key


def structural(text: str, rng: random.Random) -> str:
    """Dropped keys, wrong types, out-of-range references, NaN/huge numbers, deep nesting, very
    long strings, unicode — on the parsed document, re-serialized with random layout."""
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError):  # no longer JSON (or nested past json's recursion limit)
        return text
    parent, key = _walk(doc, rng)
    if parent is None:
        return text
    op = rng.randrange(9)
    if op == 0 and isinstance(parent, dict):
        del parent[key]
    elif op == 1:
        parent[key] = rng.choice([None, True, "x", [], {}, 1.5, -1, [[1, 2]], {"a": 1}])
    elif op == 2:
        parent[key] = rng.choice([10 ** 9, -10 ** 9, 999, -1, 0])
    elif op == 3:
        parent[key] = rng.choice([float("nan"), float("inf"), 1e308, -1e308, 1e-320])
    elif op == 4:  # spliced in as text below: json.dumps itself cannot nest this deep
        parent[key] = "__DEEP__"
    elif op == 5:
        parent[key] = "é漢字\u2028\U0001F600" * rng.randint(1, 5000)
    elif op == 6 and isinstance(parent, list):
        parent.append(parent[key])
    elif op == 7 and isinstance(parent, dict):
        parent[rng.choice(["extra", "ünïcode", ""])] = parent[key]
    else:
        if isinstance(parent, list) and len(parent) > 1:
            rng.shuffle(parent)
    out = json.dumps(doc, indent=rng.choice([None, 0, 2]), allow_nan=True, ensure_ascii=rng.random() < 0.5)
    depth = rng.randint(10, 5000)
    return out.replace('"__DEEP__"', "[" * depth + "]" * depth, 1)


MUTATIONS = (truncate, delete_span, duplicate_span, change_digit, flip_byte, structural)


def mutate(text: str, rng: random.Random, rounds: int | None = None) -> str:
    """1–3 random mutations (any operator; structural ones skip text that is no longer JSON)."""
    for _ in range(rounds or rng.randint(1, 3)):
        if not text:
            break
        text = rng.choice(MUTATIONS)(text, rng)
    return text


def mutated_documents(max_panels: int = 4):
    return st.builds(mutate, documents(max_panels), st.randoms(use_true_random=False))
