"""GSL documents ↔ IR: the canonical printer and the checked document reader.

The reader takes any JSON value (already parsed) and builds a `Garment`, reporting every
structural and consistency problem as a `Diagnostic` with the JSON path it concerns; spans are
attached later by `gslc.parse` (only when there is something to report).
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from . import geometry
from .diagnostics import Diagnostic, Severity, has_errors, make
from .ir import (Arc, Cubic, EdgeRef, Garment, Line, Meta, Panel, Placement,
                 Quadratic, Stitch)
from .precision import COORD_DECIMALS, PARAM_DECIMALS

SUPPORTED_VERSIONS = ("1.0",)
MAX_ABS_COORD = 1e6  # GSL409 beyond this (text units)
MAX_SAMPLES = 64  # N_s: more samples per curved edge would only bloat the text (GSL106 beyond)

META_KEYS = ("version", "scale", "w_ref", "samples", "panel_count", "stitch_count")
PANEL_KEYS = ("id", "name", "label", "side", "translation", "rotation", "vertices", "edges")
EDGE_KEYS = ("type", "params", "samples", "label")
STITCH_KEYS = ("stitch_id", "from_panel_id", "from_edge_index", "to_panel_id", "to_edge_index",
               "right_wrong")
PARAM_COUNT = {"line": 0, "quadratic": 2, "cubic": 4, "circle": 3}

# a code point U+D800..U+DFFF left in a decoded string: half of a surrogate pair without the
# other half (json decodes a complete `\ud83d\ude00` pair to one character)
LONE_SURROGATE = re.compile("[\ud800-\udfff]")
_NUMBER_TEXT = re.compile(r"-?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?")  # a JSON number literal
_INTEGER_TEXT = re.compile(r"-?(0|[1-9][0-9]{0,17})")  # an integer literal (within int64)


# ------------------------------------------------------------------------------ printing

_FIXED = {d: (f"%.{d}f", "-0." + "0" * d) for d in (COORD_DECIMALS, PARAM_DECIMALS)}  # format, its -0 text


def _num(x: float, decimals: int) -> str:
    """round(x, decimals) as text with that many decimals, -0 as 0."""
    if type(x) is not float:  # (an np.float64 rounds the NumPy way, not always as a float does)
        return f"{round(x, decimals) + 0.0:.{decimals}f}"  # + 0.0 turns -0.0 into 0.0
    # a float's %f digits are round()'s (both correctly rounded, ties to even): no round needed
    form, negative_zero = _FIXED[decimals]
    text = form % x
    return text[1:] if text == negative_zero else text


def _c(x: float) -> str:
    return _num(x, COORD_DECIMALS)


def _p(x: float) -> str:
    return _num(x, PARAM_DECIMALS)


@lru_cache(maxsize=None)
def _points_format(n: int) -> str:
    return "[" + ", ".join(["[%.2f, %.2f]"] * n) + "]"


def _pts_texts(points: np.ndarray, counts: list[int]) -> list[str]:
    """The text of consecutive runs of `counts[i]` points of an (N, 2) array, rounded to the
    text's decimals: one np.round and one tolist for all of them (they cost more per call than
    per number)."""
    flat = (np.round(points, COORD_DECIMALS) + 0.0).ravel().tolist()  # + 0.0 turns -0.0 into 0.0
    out, at = [], 0
    for n in counts:
        out.append(_points_format(n) % tuple(flat[at:at + 2 * n]))
        at += 2 * n
    return out


_STRING_ENCODER = json.JSONEncoder(ensure_ascii=False)  # what json.dumps(s, ensure_ascii=False) builds per call


@lru_cache(maxsize=4096)  # a dataset's garments repeat their panel names and labels
def _str(s: str) -> str:
    return _STRING_ENCODER.encode(s)


def edge_params(edge) -> list[str]:
    if isinstance(edge, Quadratic):
        return [_p(edge.control[0]), _p(edge.control[1])]
    if isinstance(edge, Cubic):
        return [_p(v) for v in (*edge.control1, *edge.control2)]
    if isinstance(edge, Arc):
        return [_p(edge.sagitta), str(int(edge.large_arc)), str(int(edge.right))]
    return []


def _curve_samples(panels, meta: Meta) -> list[np.ndarray]:
    """σ · geometry.samples(edge) of every curved edge (panels, then edges, in order), bit for bit.

    Per-edge NumPy calls on 8 points cost more than the arithmetic, so the garment's curves are
    evaluated together with geometry's own operations, term by term in its order (the same IEEE
    operations on the same operands give the same bits): Béziers as geometry.evaluate (the
    Bernstein weights computed once, on its (N, 1) shapes), arcs as geometry.arc_circle in plain
    floats with np.hypot, np.cos and np.sin called per arc on the arrays geometry gives them.
    (evaluate's t = 0 / t = 1 end fix-ups never apply: sample parameters are k / (N + 1).)"""
    t = geometry.sample_parameters(meta.samples)[:, None]
    s = 1 - t
    quad = (s * s, 2 * s * t, t * t)
    cubic = (s ** 3, 3 * s * s * t, 3 * s * t * t, t ** 3)
    out: list = []
    ends: dict[type, tuple[list, list, list]] = {Quadratic: ([], [], []), Cubic: ([], [], [])}
    slots: dict[type, list[int]] = {Quadratic: [], Cubic: [], Arc: []}
    arcs: list[tuple[float, float, float, np.ndarray, np.ndarray]] = []  # centre x, y, radius, cos, sin
    for p in panels:
        v = p.vertices
        n = len(v)
        for i, e in enumerate(p.edges):
            if isinstance(e, Line):
                continue
            kind = Quadratic if isinstance(e, Quadratic) else Cubic if isinstance(e, Cubic) else None
            if kind is None:
                (x0, y0), (x1, y1) = v[i].tolist(), v[(i + 1) % n].tolist()
                if not isinstance(e, Arc) or e.sagitta < 1e-9 or (abs(x1 - x0) < 1e-12 and abs(y1 - y0) < 1e-12):
                    out.append(geometry.samples(e, v[i], v[(i + 1) % n], meta.samples) * meta.scale)
                    continue
                arcs.append(_arc_terms(e, x0, y0, x1, y1, t[:, 0]))
                slots[Arc].append(len(out))
                out.append(None)
                continue
            p0s, p1s, controls = ends[kind]
            p0s.append(v[i])
            p1s.append(v[(i + 1) % n])
            controls.append(e.control if kind is Quadratic else e.control1 + e.control2)
            slots[kind].append(len(out))
            out.append(None)
    for kind, weights in ((Quadratic, quad), (Cubic, cubic)):
        p0s, p1s, controls = ends[kind]
        if not p0s:
            continue
        p0, p1 = np.array(p0s), np.array(p1s)
        rel = np.array(controls, float)
        d = p1 - p0
        perp = np.stack([-d[:, 1], d[:, 0]], axis=1)  # geometry.perp
        # geometry.to_absolute of each control: p0 + u·d + v·perp(d)
        cps = [p0] + [p0 + rel[:, [j]] * d + rel[:, [j + 1]] * perp for j in range(0, rel.shape[1], 2)] + [p1]
        pts = weights[0] * cps[0][:, None, :]
        for w, cp in zip(weights[1:], cps[1:]):
            pts = pts + w * cp[:, None, :]
        _fill(out, slots[kind], pts * meta.scale)
    if arcs:
        cx, cy, r, cos, sin = (np.array(a) for a in zip(*arcs))
        # geometry.evaluate: c + r · (cos, sin)
        pts = np.stack([cx[:, None] + r[:, None] * cos, cy[:, None] + r[:, None] * sin], axis=2)
        _fill(out, slots[Arc], pts * meta.scale)
    return out


def _fill(out: list, slots: list[int], rows: np.ndarray) -> None:
    for k, slot in enumerate(slots):
        out[slot] = rows[k]


def _arc_terms(e: Arc, x0: float, y0: float, x1: float, y1: float, t: np.ndarray):
    """geometry.arc_circle's centre and radius and the cos and sin of evaluate's angles at t, for
    an arc that is not flat, in their operations: (centre x, centre y, radius, cos, sin)."""
    dx, dy = x1 - x0, y1 - y0
    chord = float(np.hypot(dx, dy))
    sag = e.sagitta * chord
    r = geometry.radius_from_sagitta(e.sagitta, chord)
    bx, by = -dy / chord, dx / chord  # perp(d) / chord: the left normal
    if e.right:
        bx, by = -bx, -by
    cx, cy = (x0 + x1) / 2 + bx * (sag - r), (y0 + y1) / 2 + by * (sag - r)
    a0 = math.atan2(y0 - cy, x0 - cx)
    full = 2 * math.atan2(chord / 2, r - sag)
    ang = a0 + (full if e.right else -full) * t
    return cx, cy, r, np.cos(ang), np.sin(ang)


_LINE_TEXT = '{"type": "line"}'  # an unlabelled line's, the most common edge's


def _edge_text(edge, samples: str | None) -> str:
    if samples is None:
        if edge.label is None:
            return _LINE_TEXT
        text = f'{{"type": "{edge.kind}"'
    else:
        text = f'{{"type": "{edge.kind}", "params": [{", ".join(edge_params(edge))}], "samples": {samples}'
    return text + (f', "label": {_str(edge.label)}}}' if edge.label is not None else "}")


def print_gsl(garment: Garment, compact: bool = False) -> str:
    """Canonical GSL text of a garment (canonicalized first). `compact` drops all whitespace."""
    g = garment.canonical()
    m = g.meta
    ids = {p.name: i + 1 for i, p in enumerate(g.panels)}
    k = m.scale / m.w_ref
    curves = _curve_samples(g.panels, m)
    points = [p.vertices * m.scale for p in g.panels] + curves
    texts = _pts_texts(np.concatenate(points) if points else np.empty((0, 2)), [len(a) for a in points])
    vertex_texts, sample_texts = texts[:len(g.panels)], iter(texts[len(g.panels):])
    panels = []
    for pid, p in enumerate(g.panels, 1):
        t, r = p.placement.translation, p.placement.rotation
        head = [f'"id": {pid}', f'"name": {_str(p.name)}']
        if p.label is not None:
            head.append(f'"label": {_str(p.label)}')
        head.append(f'"side": "{p.side}"')
        edges = ",\n        ".join([_edge_text(e, None if isinstance(e, Line) else next(sample_texts))
                                    for e in p.edges])
        panels.append(
            "    {" + ", ".join(head) + ",\n"
            f'      "translation": [{_c(t[0] * k)}, {_c(t[1] * k)}, {_c(t[2])}], '
            f'"rotation": [{_c(r[0])}, {_c(r[1])}, {_c(r[2])}],\n'
            f'      "vertices": {vertex_texts[pid - 1]},\n'
            f'      "edges": [\n        {edges}\n      ]}}')
    stitches = []
    for sid, s in enumerate(g.stitches, 1):
        txt = (f'{{"stitch_id": {sid}, "from_panel_id": {ids[s.a.panel]}, "from_edge_index": {s.a.edge}, '
               f'"to_panel_id": {ids[s.b.panel]}, "to_edge_index": {s.b.edge}')
        stitches.append("    " + txt + (', "right_wrong": 1}' if s.right_wrong else "}"))
    meta = (f'"meta": {{"version": "{m.version}", "scale": {_c(m.scale)}, "w_ref": {_c(m.w_ref)}, '
            f'"samples": {m.samples}, "panel_count": {len(g.panels)}, "stitch_count": {len(g.stitches)}}}')
    text = ("{\n  " + meta + ',\n  "panels": [\n' + ",\n".join(panels) + "\n  ],\n"
            '  "stitches": [' + ("\n" + ",\n".join(stitches) + "\n  " if stitches else "") + "]\n}\n")
    if compact:
        return compact_text(text)
    return text


def compact_text(text: str) -> str:
    """Drop every whitespace character outside strings."""
    if "\\" not in text:  # no escapes: every `"` opens or closes a string (C-speed splits, ~7x faster)
        parts = text.split('"')
        parts[::2] = ["".join(p.split()) for p in parts[::2]]  # (str.split() splits at what isspace() is)
        return '"'.join(parts) + "\n"
    return compact_by_characters(text)


def compact_by_characters(text: str) -> str:
    """compact_text character by character, escapes and all (its definition, and its way with
    text that has escapes)."""
    out, in_str, esc = [], False, False
    for ch in text:
        if in_str:
            out.append(ch)
            if esc:
                esc = False
            elif ch == "\\":
                esc = True
            elif ch == '"':
                in_str = False
        elif ch == '"':
            in_str = True
            out.append(ch)
        elif not ch.isspace():
            out.append(ch)
    return "".join(out) + "\n"


# ------------------------------------------------------------------------------ reading

class _Reader:
    """Typed access to a JSON value with diagnostics that carry JSON paths."""

    def __init__(self, may_have_bools: bool = True, recover: bool = False):
        self.diags: list[Diagnostic] = []
        self.may_have_bools = may_have_bools  # False: the text has no true/false literal at all
        self.recover = recover  # build what can be built; say what was left out in `recovered`
        self.recovered: list[Diagnostic] = []

    def left_out(self, code, msg, path, fix):
        """Recover mode: record an item dropped (GSL602/603) or defaulted (GSL608)."""
        self.recovered.append(make(code, msg, path, fix=fix))

    def err(self, code, msg, path, **kw):
        self.diags.append(make(code, msg, path, **kw))

    def obj(self, v, path, what) -> dict | None:
        if not isinstance(v, dict):
            self.err("GSL102", f"{what} must be an object, found {json_type(v)}", path)
            return None
        return v

    def field(self, o: dict, key, path, what, required=True, default=None):
        """The value of `key`; `default` when absent (GSL101 if required). A present null is
        GSL102, not an absent field: GSL has no null, and reading it as absent would drop the
        item it belongs to (a stitch end, a label) without a word. None then stands for both."""
        if key not in o:
            if required:
                self.err("GSL101", f"{what} has no `{key}`", path, help=f"add the `{key}` field")
            return default
        v = o[key]
        if v is None:
            self.err("GSL102", f"{what}: `{key}` is null", path + (key,),
                     help="GSL has no null: give the value" + ("" if required else " or leave the key out"))
        return v

    def unknown(self, o: dict, allowed, path, what):
        for k in o:
            if k not in allowed:
                self.err("GSL103", f"unknown field `{printable(k)}` in {what}", path + (k,),
                         help=f"{what} fields are: {', '.join(allowed)}")

    def _wrong_type(self, v, path, what, expected: str, literal: re.Pattern):
        """GSL102 for a value of the wrong JSON type. A number written as a string ("12.5") is
        told so; recover mode reads the number in it (GSL608) and returns it; else None."""
        if not (isinstance(v, str) and literal.fullmatch(v)):
            self.err("GSL102", f"{what} must be {expected}, found {json_type(v)}", path)
            return None
        self.err("GSL102", f"{what} must be {expected}, found the string {v!r}", path,
                 help=f"write {v} without quotes")
        if not self.recover:
            return None
        self.left_out("GSL608", f"{what} is the string {v!r}", path, f"read as the number {v}")
        return float(v) if literal is _NUMBER_TEXT else int(v)

    def _finite(self, x: float, path, what) -> bool:
        if math.isfinite(x):
            return True
        self.err("GSL005", f"{what} is {'NaN' if x != x else 'beyond the range of a double (|x| < 1.8e308)'}",
                 path, help="GSL numbers are finite decimals")
        return False

    def number(self, v, path, what, decimals=None) -> float | None:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            v = self._wrong_type(v, path, what, "a number", _NUMBER_TEXT)
            if v is None:
                return None
        try:
            x = float(v)
        except OverflowError:  # an int beyond the double range (in a JSON value built in Python)
            x = math.copysign(math.inf, v)
        if not self._finite(x, path, what):
            return None
        if abs(x) > MAX_ABS_COORD:
            self.err("GSL409", f"{what} = {x:g} is out of range (|x| <= {MAX_ABS_COORD:g})", path)
            return None
        if decimals is not None and round(x, decimals) != x:
            self.err("GSL301", f"{what} = {v!r} has more than {decimals} decimals", path,
                     help="run `gslc fmt` to round it")
        return x

    def integer(self, v, path, what, lo=None, hi=None) -> int | None:
        if isinstance(v, bool) or not isinstance(v, int):
            if isinstance(v, float) and not self._finite(v, path, what):
                return None
            if isinstance(v, float) and v.is_integer():
                self.err("GSL102", f"{what} must be an integer, found {v!r}", path)
                return int(v)
            v = self._wrong_type(v, path, what, "an integer", _INTEGER_TEXT)
            if v is None:
                return None
        if lo is not None and v < lo:
            self.err("GSL106", f"{what} must be >= {lo}, found {v}", path)
            return None
        if hi is not None and v > hi:
            self.err("GSL106", f"{what} must be <= {hi}, found {v}", path)
            return None
        return v

    def flag(self, v, path, what) -> bool | None:
        if isinstance(v, bool):
            return v
        if not isinstance(v, (int, float)):
            v = self._wrong_type(v, path, what, "0 or 1", _INTEGER_TEXT)
            if v is None:
                return None
        if v in (0, 1) and not isinstance(v, float):
            return bool(v)
        self.err("GSL106", f"{what} must be 0 or 1, found {v!r}", path)
        return None

    def string(self, v, path, what) -> str | None:
        if not isinstance(v, str):
            self.err("GSL102", f"{what} must be a string, found {json_type(v)}", path)
            return None
        if v.isascii() or not LONE_SURROGATE.search(v):
            return v
        # no UTF-8 text holds it: printing it (fmt, repair, lower, render) would fail
        self.err("GSL008", f"{what} \"{printable(v)}\" holds a lone surrogate", path,
                 help="a \\uD800-\\uDFFF escape must be one half of a surrogate pair; write the character itself")
        if not self.recover:
            return None
        self.left_out("GSL608", f"{what} holds a lone surrogate", path, "replaced it by U+FFFD")
        return LONE_SURROGATE.sub("\ufffd", v)

    def array(self, v, path, what, length=None) -> list | None:
        if not isinstance(v, list):
            self.err("GSL102", f"{what} must be an array, found {json_type(v)}", path)
            return None
        if length is not None and len(v) != length:
            self.err("GSL104", f"{what} must have {length} elements, found {len(v)}", path)
            return None
        return v

    def _fast_points(self, arr: list, decimals) -> np.ndarray | None:
        """Vectorized read of a clean (n, 2) number array; None sends it to the checked path."""
        if self.may_have_bools or not all(type(p) is list and len(p) == 2 for p in arr):
            return None
        try:
            a = np.array(arr)  # no dtype: numpy would read the string "12.5" as a number
        except (TypeError, ValueError):
            return None
        if a.dtype.kind not in "fi":  # strings, nulls, huge integers: the checked path says which
            return None
        a = a.astype(np.float64, copy=False).reshape(-1, 2)
        if not np.isfinite(a).all() or (np.abs(a) > MAX_ABS_COORD).any() or \
                (decimals is not None and (np.round(a, decimals) != a).any()):
            return None
        return a

    def vector(self, v, path, what, length, decimals) -> list[float] | None:
        arr = self.array(v, path, what, length)
        if arr is None:
            return None
        vals = [self.number(x, path + (i,), f"{what}[{i}]", decimals) for i, x in enumerate(arr)]
        return None if any(x is None for x in vals) else vals

    def points(self, v, path, what, decimals) -> np.ndarray | None:
        arr = self.array(v, path, what)
        if arr is None:
            return None
        fast = self._fast_points(arr, decimals)
        if fast is not None:
            return fast
        out = []
        for i, p in enumerate(arr):
            xy = self.vector(p, path + (i,), f"{what}[{i}]", 2, decimals)
            if xy is None:
                return None
            out.append(xy)
        return np.array(out, float).reshape(-1, 2)


def printable(s: str) -> str:
    """A string from the input as a message can show it: escapes for what no terminal prints
    (control characters, lone surrogates)."""
    return s if s.isprintable() else s.encode("unicode_escape", "backslashreplace").decode("ascii")


def json_type(v) -> str:
    if v is None:
        return "null"
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
            list: "an array", dict: "an object"}.get(type(v), type(v).__name__)


@dataclass
class ReadResult:
    garment: Garment | None
    diagnostics: list[Diagnostic]
    # recover mode only: what was dropped or defaulted to build `garment` despite errors
    recovered: list[Diagnostic] = field(default_factory=list)


def read_document(doc: Any, may_have_bools: bool = True, recover: bool = False) -> ReadResult:
    """Build the IR from a parsed GSL document, with every problem as a diagnostic.

    Returns a garment whenever the structure allows one (possibly with consistency errors,
    for the analysis and repair passes); None when it does not. With `recover` (what
    `gslc repair` reads with), unreadable panels and stitches are left out and missing or
    invalid meta fields, rotations and curves take defaults, each listed in `recovered`, and a
    curve whose samples agree among themselves but not with its params is refitted to them.
    The diagnostics are those of a plain read plus those of the parts a plain read stops before."""
    r = _Reader(may_have_bools, recover)
    root = r.obj(doc, (), "the document")
    if root is None:
        return ReadResult(None, r.diags)
    r.unknown(root, ("meta", "panels", "stitches"), (), "the document")
    meta, counts = _read_meta(r, r.field(root, "meta", (), "the document"))
    panels_v = r.field(root, "panels", (), "the document")
    stitches_v = r.field(root, "stitches", (), "the document")
    panels, id_map = _read_panels(r, panels_v, meta)
    stitches = _read_stitches(r, stitches_v, id_map) if id_map is not None else None
    if counts is not None and panels is not None and counts[0] is not None and counts[0] != len(panels_v):
        r.err("GSL201", f"meta.panel_count is {counts[0]} but there are {len(panels_v)} panels",
              ("meta", "panel_count"), help=f"set panel_count to {len(panels_v)}")
    if counts is not None and isinstance(stitches_v, list) and counts[1] is not None and counts[1] != len(stitches_v):
        r.err("GSL201", f"meta.stitch_count is {counts[1]} but there are {len(stitches_v)} stitches",
              ("meta", "stitch_count"), help=f"set stitch_count to {len(stitches_v)}")
    if recover and panels and stitches is None:
        r.left_out("GSL608", "the stitches could not be read", ("stitches",), "read as no stitches")
        stitches = []
    if meta is None or panels is None or stitches is None:
        return ReadResult(None, r.diags, r.recovered)
    g = Garment(tuple(panels), tuple(stitches), meta)
    if g.canonical().stitches != g.stitches:
        r.err("GSL303", "stitches are not in canonical order", ("stitches",),
              help="each stitch lists its lower (panel id, edge index) end first, stitches sorted by ends; "
                   "`gslc fmt` reorders them")
    return ReadResult(g, r.diags, r.recovered)


def _read_meta(r: _Reader, v):
    o = r.obj(v, ("meta",), "meta") if v is not None else None
    if o is None:
        return (_recovered_meta(r, None, None, None, None) if r.recover else None), None
    p = ("meta",)
    r.unknown(o, META_KEYS, p, "meta")
    version = r.field(o, "version", p, "meta")
    version = r.string(version, p + ("version",), "meta.version") if version is not None else None
    unsupported = version is not None and version not in SUPPORTED_VERSIONS
    if unsupported:
        r.err("GSL107", f"GSL version {version!r} is not supported (this gslc reads {', '.join(SUPPORTED_VERSIONS)})",
              p + ("version",))
        version = None
    scale = _positive(r, r.field(o, "scale", p, "meta"), p + ("scale",), "meta.scale")
    w_ref = _positive(r, r.field(o, "w_ref", p, "meta"), p + ("w_ref",), "meta.w_ref")
    ns = r.field(o, "samples", p, "meta")
    ns = r.integer(ns, p + ("samples",), "meta.samples", lo=1, hi=MAX_SAMPLES) if ns is not None else None
    pc = r.field(o, "panel_count", p, "meta")
    pc = r.integer(pc, p + ("panel_count",), "meta.panel_count", lo=0) if pc is not None else None
    sc = r.field(o, "stitch_count", p, "meta")
    sc = r.integer(sc, p + ("stitch_count",), "meta.stitch_count", lo=0) if sc is not None else None
    if None in (version, scale, w_ref, ns):
        # a document of another version is not guessed at, even for repair
        recovered = r.recover and not unsupported
        return (_recovered_meta(r, version, scale, w_ref, ns) if recovered else None), (pc, sc)
    return Meta(scale=scale, samples=ns, w_ref=w_ref, version=version), (pc, sc)


def _recovered_meta(r: _Reader, version, scale, w_ref, samples) -> Meta:
    """Recover mode: each missing or invalid meta field takes its default value."""
    values = dict(version=version, scale=scale, w_ref=w_ref, samples=samples)
    for key, value in values.items():
        if value is None:
            values[key] = getattr(Meta(), key)
            r.left_out("GSL608", f"meta.{key} is missing or invalid", ("meta", key), f"assumed {key} = {values[key]}")
    return Meta(**values)


def _positive(r, v, path, what):
    if v is None:
        return None
    x = r.number(v, path, what, COORD_DECIMALS)
    smallest = 10 ** -COORD_DECIMALS  # the text cannot hold a smaller positive value
    if x is not None and round(x, COORD_DECIMALS) < smallest:
        r.err("GSL106", f"{what} must be at least {smallest:g}, found {x:g}", path)
        return None
    return x


def _read_panels(r: _Reader, v, meta: Meta | None):
    arr = r.array(v, ("panels",), "panels") if v is not None else None
    if arr is None:
        return None, None
    # id → panel; None for a panel that could not be read (its stitches are not reported again)
    panels, id_map, ok = [], {}, True
    names = set()
    for i, pv in enumerate(arr):
        path = ("panels", i)
        o = r.obj(pv, path, f"panels[{i}]")
        if o is None:
            ok = False
            id_map.setdefault(i + 1, None)
            if r.recover:
                r.left_out("GSL602", f"panels[{i}] is not an object", path, "panel left out")
            continue
        pid = r.field(o, "id", path, f"panels[{i}]")
        pid = r.integer(pid, path + ("id",), "panel id", lo=1) if pid is not None else None
        if pid is None and r.recover and i + 1 not in id_map:
            pid = i + 1  # stitches of a canonical document use position + 1
        if pid is not None and pid != i + 1:
            r.err("GSL202", f"panel at position {i + 1} has id {pid}", path + ("id",),
                  help="panel ids are 1..P in order; `gslc fmt` renumbers them")
        if pid is not None and pid in id_map:
            r.err("GSL202", f"panel id {pid} is used twice", path + ("id",), severity=Severity.ERROR)
            pid = None
        panel = _read_panel(r, o, path, meta)
        if panel is None:
            ok = False
            id_map.setdefault(pid or i + 1, None)
            if r.recover:
                r.left_out("GSL602", f"panel at position {i + 1} cannot be read", path,
                           "panel left out, with the stitches that name it")
            continue
        if panel.name in names:
            r.err("GSL211", f"panel name {panel.name!r} is used twice", path + ("name",))
            ok = False
            id_map.setdefault(pid or i + 1, None)
            if r.recover:
                r.left_out("GSL602", f"panel at position {i + 1} repeats the name {panel.name!r}", path,
                           "second panel of that name left out")
            continue
        names.add(panel.name)
        if pid is not None:
            id_map[pid] = panel
        panels.append(panel)
    sorted_names = sorted(p.name for p in panels)
    if ok and [p.name for p in panels] != sorted_names:
        first = next(i for i, (a, b) in enumerate(zip(panels, sorted_names)) if a.name != b)
        r.err("GSL210", f"panel {panels[first].name!r} is out of name order", ("panels", first, "name"),
              help="canonical GSL sorts panels by name; `gslc fmt` reorders them")
    return (panels if ok or r.recover else None), id_map


def _read_panel(r: _Reader, o: dict, path, meta: Meta | None) -> Panel | None:
    what = f"panel {path[1] + 1}"
    r.unknown(o, PANEL_KEYS, path, what)
    name = r.field(o, "name", path, what)
    name = r.string(name, path + ("name",), "panel name") if name is not None else None
    if name is not None:
        what = f"panel {name!r}"
    label = r.field(o, "label", path, what, required=False)
    if label is not None:
        label = r.string(label, path + ("label",), "panel label")
    side = r.field(o, "side", path, what)
    if side is not None and side not in ("front", "back"):
        r.err("GSL106", f"{what}: side must be \"front\" or \"back\", found {side!r}", path + ("side",))
        side = None
    t = r.field(o, "translation", path, what)
    t = r.vector(t, path + ("translation",), f"{what} translation", 3, COORD_DECIMALS) if t is not None else None
    rot = r.field(o, "rotation", path, what)
    rot = r.vector(rot, path + ("rotation",), f"{what} rotation", 3, COORD_DECIMALS) if rot is not None else None
    verts = r.field(o, "vertices", path, what)
    verts = r.points(verts, path + ("vertices",), f"{what} vertices", COORD_DECIMALS) if verts is not None else None
    edges_v = r.field(o, "edges", path, what)
    edges_v = r.array(edges_v, path + ("edges",), f"{what} edges") if edges_v is not None else None
    if None in (name, t) or verts is None or edges_v is None or meta is None:
        return None
    if rot is None:
        if not r.recover:
            return None
        rot = [0.0, 0.0, 0.0]
        r.left_out("GSL608", f"{what} has no usable rotation", path + ("rotation",), "assumed rotation [0, 0, 0]")
    if len(edges_v) != len(verts):
        r.err("GSL203", f"{what} has {len(verts)} vertices but {len(edges_v)} edges", path + ("edges",),
              help="edge i runs from vertex i to vertex i+1 (mod n): give one edge per vertex")
        return None
    if side is not None and side != ("front" if t[2] >= 0 else "back"):
        r.err("GSL207", f"{what} is marked {side} but t_z = {t[2]:g}", path + ("side",),
              help=f"side is {'front' if t[2] >= 0 else 'back'} for this t_z")
    vcm = verts / meta.scale
    edges = []
    for i, ev in enumerate(edges_v):
        e = _read_edge(r, ev, path + ("edges", i), f"{what} edge {i}", vcm[i], vcm[(i + 1) % len(vcm)], meta)
        if e is None:
            if not r.recover:
                return None
            label = ev.get("label") if isinstance(ev, dict) else None
            e = Line(label if isinstance(label, str) and not LONE_SURROGATE.search(label) else None)
            r.left_out("GSL608", f"{what} edge {i} cannot be read", path + ("edges", i), "read as a straight line")
        edges.append(e)
    k = meta.w_ref / meta.scale
    placement = Placement((t[0] * k, t[1] * k, t[2]), tuple(rot))
    return Panel(name, vcm, tuple(edges), placement, label)


def _read_edge(r: _Reader, v, path, what, p0, p1, meta: Meta):
    o = r.obj(v, path, what)
    if o is None:
        return None
    r.unknown(o, EDGE_KEYS, path, what)
    kind = r.field(o, "type", path, what)
    if kind is None or r.string(kind, path + ("type",), f"{what} type") is None:
        return None
    if kind not in PARAM_COUNT:
        r.err("GSL105", f"{what} has unknown type {kind!r}", path + ("type",),
              help="edge types are line, quadratic, cubic, circle")
        return None
    label = r.field(o, "label", path, what, required=False)
    if label is not None:
        label = r.string(label, path + ("label",), f"{what} label")
    if kind == "line":
        for key in ("params", "samples"):
            if key in o:
                r.err("GSL204" if key == "samples" else "GSL104",
                      f"{what} is a line and carries no {key}", path + (key,),
                      help=f"remove `{key}` or give the edge a curve type")
        return Line(label)
    samples = None
    if "samples" not in o:
        r.err("GSL205", f"{what} is curved but has no samples (expected {meta.samples})", path,
              help="`gslc fmt` adds them")
    else:
        samples = r.points(o["samples"], path + ("samples",), f"{what} samples", COORD_DECIMALS)
        if samples is not None and len(samples) != meta.samples:
            r.err("GSL205", f"{what} has {len(samples)} samples, expected {meta.samples}", path + ("samples",))
            samples = None
    samples_cm = None if samples is None else samples / meta.scale
    degenerate = bool(p0[0] == p1[0] and p0[1] == p1[1])
    edge = _edge_from_params(r, o, path, what, kind, label, p0, p1, samples_cm is not None and not degenerate)
    if edge is None:
        if samples_cm is None or degenerate:
            return None
        edge = geometry.fit_from_samples(kind, p0, p1, samples_cm, label)
        r.err("GSL209", f"{what}: {kind} parameters recovered from its {len(samples_cm)} samples", path + ("params",),
              fix=f"params = [{', '.join(edge_params(edge))}]")
        return edge
    along = None if degenerate else geometry.samples(edge, p0, p1, meta.samples)  # the curve its params give
    if samples_cm is not None and along is not None:
        dev = float(np.abs(along - samples_cm).max())
        # quantization moves a sample by at most half a unit of the last decimal
        tol = 0.5 * 10 ** -COORD_DECIMALS / meta.scale + 1e-9
        if dev > 2 * tol:
            r.err("GSL208", f"{what}: samples are up to {dev * 10:.2f} mm off the curve its params give",
                  path + ("samples",), help="`gslc fmt` recomputes the samples from the params")
            if r.recover:  # samples that agree among themselves outvote a corrupt parameter
                with np.errstate(all="ignore"):
                    fit = geometry.fit_from_samples(kind, p0, p1, samples_cm, label)
                    fit_dev = float(np.abs(geometry.samples(fit, p0, p1, meta.samples) - samples_cm).max())
                if fit_dev <= 2 * tol:
                    r.left_out("GSL608", f"{what}: its samples lie on one {kind} curve, its params give another",
                               path + ("params",), f"params = [{', '.join(edge_params(fit))}], fitted to the samples")
                    return fit
    if along is not None and not np.abs(along * meta.scale).max() <= MAX_ABS_COORD:
        # its samples, as `gslc fmt` would print them, are beyond what a document holds
        r.err("GSL409", f"{what}: the curve its params give reaches {np.abs(along * meta.scale).max():g}, "
              f"out of range (|x| <= {MAX_ABS_COORD:g})", path + ("params",))
        return None
    return edge


def _edge_from_params(r: _Reader, o, path, what, kind, label, p0, p1, fallback: bool = False):
    """The edge its params give; None when they are unusable. With `fallback` (usable samples
    exist), missing params are not an error: the caller recovers them (GSL209)."""
    if "params" not in o:
        if not fallback:
            r.err("GSL101", f"{what} has no `params`", path, help=f"a {kind} edge has {PARAM_COUNT[kind]} params")
        return None
    arr = r.array(o["params"], path + ("params",), f"{what} params", PARAM_COUNT[kind])
    if arr is None:
        return None
    pp = path + ("params",)
    if kind == "circle":
        s = r.number(arr[0], pp + (0,), f"{what} sagitta", PARAM_DECIMALS)
        large = r.flag(arr[1], pp + (1,), f"{what} large_arc")
        right = r.flag(arr[2], pp + (2,), f"{what} right")
        if None in (s, large, right):
            return None
        if s <= 0:
            r.err("GSL106", f"{what}: the sagitta must be positive, found {s:g}", pp + (0,))
            return None
        if large != (s > 0.5) and abs(s - 0.5) > 10 ** -PARAM_DECIMALS:
            r.err("GSL212", f"{what}: large_arc = {int(large)} but the sagitta is {s:g}", pp + (1,),
                  help=f"large_arc is {int(s > 0.5)} for this sagitta")
        return Arc(s, large, right, label)
    vals = [r.number(x, pp + (i,), f"{what} params[{i}]", PARAM_DECIMALS) for i, x in enumerate(arr)]
    if any(x is None for x in vals):
        return None
    if kind == "quadratic":
        return Quadratic((vals[0], vals[1]), label)
    return Cubic((vals[0], vals[1]), (vals[2], vals[3]), label)


def _read_stitches(r: _Reader, v, id_map: dict):
    arr = r.array(v, ("stitches",), "stitches") if v is not None else None
    if arr is None:
        return None
    out, used = [], {}
    for i, sv in enumerate(arr):
        path = ("stitches", i)
        what = f"stitch {i + 1}"
        o = r.obj(sv, path, what)
        if o is None:
            if not r.recover:
                return None
            r.left_out("GSL603", f"{what} is not an object", path, "stitch left out")
            continue
        r.unknown(o, STITCH_KEYS, path, what)
        sid = r.field(o, "stitch_id", path, what)
        sid = r.integer(sid, path + ("stitch_id",), "stitch id", lo=1) if sid is not None else None
        if sid is not None and sid != i + 1:
            r.err("GSL202", f"stitch at position {i + 1} has id {sid}", path + ("stitch_id",),
                  help="stitch ids are 1..S in order; `gslc fmt` renumbers them")
        ends = []
        for end in ("from", "to"):
            pk, ek = f"{end}_panel_id", f"{end}_edge_index"
            pid, eid = r.field(o, pk, path, what), r.field(o, ek, path, what)
            pid = r.integer(pid, path + (pk,), f"{what} {pk}", lo=1) if pid is not None else None
            eid = r.integer(eid, path + (ek,), f"{what} {ek}", lo=0) if eid is not None else None
            if pid is None or eid is None:
                ends.append(None)
                continue
            panel = id_map.get(pid)
            if panel is None:
                if pid not in id_map:  # (a panel that could not be read was reported already)
                    r.err("GSL206", f"{what}: {pk} {pid} names no panel (ids are 1..{len(id_map)})",
                          path + (pk,))
                ends.append(None)
            elif eid >= len(panel.edges):
                r.err("GSL206", f"{what}: panel {panel.name!r} (id {pid}) has {len(panel.edges)} edges, "
                      f"no edge {eid}", path + (ek,))
                ends.append(None)
            else:
                ends.append(EdgeRef(panel.name, eid))
        rw = r.field(o, "right_wrong", path, what, required=False, default=0)
        rw = r.flag(rw, path + ("right_wrong",), f"{what} right_wrong") if rw is not None else None
        if rw is None and r.recover and None not in ends:
            rw = False
            r.left_out("GSL608", f"{what} has an invalid right_wrong", path + ("right_wrong",), "assumed right_wrong = 0")
        if None in ends or rw is None:
            if r.recover:
                r.left_out("GSL603", f"{what} has an end that names no readable panel edge", path, "stitch left out")
            continue
        a, b = ends
        if a == b:
            r.err("GSL213", f"{what} joins edge {a.edge} of panel {a.panel!r} to itself", path)
            if r.recover:
                r.left_out("GSL603", f"{what} joins an edge to itself", path, "stitch left out")
            continue
        for ref, end in ((a, "from"), (b, "to")):
            if ref in used:
                r.err("GSL213", f"{what}: edge {ref.edge} of panel {ref.panel!r} is already in stitch {used[ref]}",
                      path + (f"{end}_edge_index",), help="an edge belongs to at most one stitch")
            used.setdefault(ref, i + 1)
        out.append(Stitch(a, b, rw))
    return out


def is_clean(result: ReadResult) -> bool:
    return result.garment is not None and not has_errors(result.diagnostics)
