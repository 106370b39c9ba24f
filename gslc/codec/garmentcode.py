"""GarmentCode / GarmentCodeData sewing-pattern specifications ↔ IR.

`spec_to_garment` reads a `*_specification.json` value (any units, relative or legacy
absolute curvature, non-chained edge loops) into exact IR; `encode` quantizes it to what
canonical GSL holds. `garment_to_spec` writes a specification GarmentCode's loader accepts.
"""
from __future__ import annotations

import json
import math
from dataclasses import replace
from functools import lru_cache
from itertools import chain
from typing import Any

import numpy as np

from .. import geometry
from ..diagnostics import Diagnostic, has_errors, make
from ..document import LONE_SURROGATE, MAX_ABS_COORD, json_type, printable
from ..ir import (Arc, Cubic, EdgeRef, Garment, Line, Meta, Panel, Placement, Quadratic, Stitch)
from ..parse import MAX_DOCUMENT_BYTES, int_literal, read_bounded, too_large
from ..quantize import quantize


# units_in_meter GSL accepts: metres (1) to tenths of a millimetre (10,000); GarmentCode writes 100.
# Outside, a unit is a typo whose garment would come out scaled by orders of magnitude (or
# mirrored, for a negative one).
UNITS_IN_METER_RANGE = (1.0, 10_000.0)


class _Unusable(Exception):
    """A part of the specification the encoder cannot use; `diagnostic` says why."""

    def __init__(self, code: str, message: str, path=()):
        super().__init__(message)
        self.diagnostic = make(code, message, path)


def _shown(v) -> str:
    """A JSON value as a message shows it: scalars as written (shortened), containers by type."""
    if isinstance(v, (dict, list)) or v is None:
        return json_type(v) if v or v is None else f"an empty {json_type(v).split()[-1]}"
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


_REAL_TYPES = frozenset((int, float))  # JSON numbers, by exact type: bool is an int subclass
_LINE = Line()  # (IR objects are immutable: every unlabelled line of a garment can be this one)


def _number(v, what: str, path) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _Unusable("GSL705", f"{what} must be a number, found {_shown(v)}", path)
    try:
        x = float(v)
    except OverflowError:  # an integer literal beyond the double range
        x = math.inf
    if not math.isfinite(x):
        raise _Unusable("GSL706", f"{what} is {_shown(v) if x == x else 'NaN'}: not a finite number", path)
    return x


def _plain_numbers(v, n: int) -> list[float] | None:
    """v as floats when it is a list of n finite JSON numbers, else None: the usual case checked
    at once, before any message or path is built (`_numbers` says what is wrong)."""
    if type(v) is list and len(v) == n and {*map(type, v)} <= _REAL_TYPES:
        try:
            xs = [float(x) for x in v]
        except OverflowError:  # an integer literal beyond the double range
            return None
        if all(map(math.isfinite, xs)):
            return xs
    return None


def _numbers(v, n: int, what: str, path) -> list[float]:
    xs = _plain_numbers(v, n)
    if xs is not None:
        return xs
    if not isinstance(v, list) or len(v) != n:
        found = f"{len(v)} elements" if isinstance(v, list) else _shown(v)
        raise _Unusable("GSL705", f"{what} must be an array of {n} numbers, found {found}", path)
    return [_number(x, f"{what}[{i}]", path + (i,)) for i, x in enumerate(v)]


def _flag(v, what: str, path) -> bool:
    if isinstance(v, (bool, int)) and v in (0, 1):  # GarmentCode writes 0/1, Python's json True/False
        return bool(v)
    raise _Unusable("GSL705", f"{what} must be 0 or 1, found {_shown(v)}", path)


def _text(v, what: str, path) -> str:
    if not isinstance(v, str):
        raise _Unusable("GSL705", f"{what} must be a string, found {_shown(v)}", path)
    if not v.isascii() and LONE_SURROGATE.search(v):
        raise _Unusable("GSL008", f"{what} \"{printable(v)}\" holds a lone surrogate", path)
    return v


def _optional(o: dict, key: str, what: str, path, default=None):
    """A key GarmentCode may leave out; present, it must have a value (null is none)."""
    if key not in o:
        return default
    if o[key] is None:
        raise _Unusable("GSL705", f"{what}: `{key}` is null", path + (key,))
    return o[key]


def _parameters(edge) -> tuple[float, ...]:
    """The numbers a curve's GSL `params` print (its flags aside)."""
    if isinstance(edge, Quadratic):
        return edge.control
    if isinstance(edge, Cubic):
        return edge.control1 + edge.control2
    return (edge.sagitta,) if isinstance(edge, Arc) else ()


def _rel_control(pt: list[float], p0: list[float], p1: list[float], absolute: bool):
    if absolute:
        return geometry.to_relative(np.asarray(pt, float), np.asarray(p0), np.asarray(p1))
    return (pt[0], pt[1])


_CONTROL_POINTS = {"quadratic": 1, "cubic": 2}


def _edge_from_curvature(cur, p0, p1, label, absolute: bool, unit: float, where, path, diags):
    """IR edge from a GarmentCode `curvature` value over the end points p0 → p1 ([x, y], cm)."""
    if cur is None:
        return Line(label)
    if isinstance(cur, list):  # legacy: a single relative quadratic control point
        control = _numbers(cur, 2, f"{where} curvature", path)
        diags.append(make("GSL704", f"{where}: legacy `curvature: [u, v]` read as a quadratic control point", path))
        return Quadratic(_rel_control(control, p0, p1, absolute), label)
    if not isinstance(cur, dict):
        raise _Unusable("GSL705", f"{where} curvature must be an object, found {_shown(cur)}", path)
    kind, params = cur.get("type"), cur.get("params")
    kind = kind if isinstance(kind, str) else None  # (any JSON value: a list is no key of a dict)
    pp = path + ("params",)
    if kind in _CONTROL_POINTS:
        k = _CONTROL_POINTS[kind]
        if not isinstance(params, list) or len(params) != k:
            raise _Unusable("GSL705", f"{where}: a {kind} curvature has {k} control point(s) [u, v] in `params`, "
                            f"found {_shown(params)}", pp)
        controls = [_rel_control(_plain_numbers(c, 2) or _numbers(c, 2, f"{where} params[{i}]", pp + (i,)),
                                 p0, p1, absolute) for i, c in enumerate(params)]
        return Quadratic(*controls, label) if kind == "quadratic" else Cubic(*controls, label)
    if kind == "circle":
        if not isinstance(params, list) or len(params) != 3:
            raise _Unusable("GSL705", f"{where}: a circle curvature's `params` are [radius, large_arc, right], "
                            f"found {_shown(params)}", pp)
        radius = _number(params[0], f"{where} radius", pp + (0,))
        large, right = _flag(params[1], f"{where} large_arc", pp + (1,)), _flag(params[2], f"{where} right", pp + (2,))
        chord = float(np.hypot(p1[0] - p0[0], p1[1] - p0[1]))
        if radius <= 0 or chord == 0:
            raise _Unusable("GSL705", f"{where}: no circle of radius {radius:g} runs through end points "
                            f"{chord:g} cm apart", pp)
        s = geometry.sagitta_from_radius(radius * unit, chord, large)
        return Arc(s, s > 0.5, right, label)
    raise _Unusable("GSL705", f"{where}: unknown curvature type {_shown(cur.get('type'))} (quadratic, cubic or circle)",
                    path + ("type",))


def _endpoints(edges_v, n: int, where: str, path) -> list[tuple[int, int]]:
    if not isinstance(edges_v, list) or not edges_v:
        raise _Unusable("GSL705", f"{where} `edges` must be a non-empty array, found {_shown(edges_v)}", path)
    ends_vs = [ev.get("endpoints") if type(ev) is dict else None for ev in edges_v]
    listed, pairs, _ = _chained(n)
    # the usual panel at once: edges [i, i+1] in order, ints (not bools or floats that equal them)
    if ends_vs == listed and {*map(type, chain.from_iterable(ends_vs))} == {int}:
        return pairs
    ends = []
    for k, (ev, ends_v) in enumerate(zip(edges_v, ends_vs)):
        if not (type(ends_v) is list and len(ends_v) == 2 and type(ends_v[0]) is int and type(ends_v[1]) is int
                and 0 <= ends_v[0] < n and 0 <= ends_v[1] < n):
            raise _Unusable("GSL705", f"{where} edge {k}: `endpoints` must be two indices of its {n} vertices, "
                            f"found {_shown(ends_v) if isinstance(ev, dict) else _shown(ev)}", path + (k,))
        ends.append((ends_v[0], ends_v[1]))
    return ends


@lru_cache(maxsize=256)
def _chained(n: int) -> tuple[list[list[int]], list[tuple[int, int]], list[tuple[int, bool]]]:
    """The endpoints of n edges listed along their loop, as JSON lists and as pairs, and _chain's
    order of them (shared by every such panel: never modified)."""
    pairs = [(i, (i + 1) % n) for i in range(n)]
    return [list(e) for e in pairs], pairs, [(i, False) for i in range(n)]


def _chain(ends, n, where, diags):
    """Order edges into the loop v0 → v1 → ...; returns [(source index, reversed?)] and the
    vertex order (None: as listed), or None when the endpoints do not form one loop."""
    _, pairs, order = _chained(n)
    if ends == pairs:
        return order, None
    by_vertex: dict[int, list[int]] = {}
    for k, (a, b) in enumerate(ends):
        by_vertex.setdefault(a, []).append(k)
        by_vertex.setdefault(b, []).append(k)
    if len(ends) != n or any(len(v) != 2 for v in by_vertex.values()) or len(by_vertex) != n:
        return None
    # start at vertex 0 towards its lower-numbered neighbour: keeps the vertex order when the
    # vertices are listed along the loop and only the edge list is shuffled or reversed
    order, verts, used = [], [], set()
    cur_v = 0 if 0 in by_vertex else min(by_vertex)
    k = min(by_vertex[cur_v], key=lambda j: ends[j][1] if ends[j][0] == cur_v else ends[j][0])
    while len(order) < n:
        a, b = ends[k]
        rev = a != cur_v
        order.append((k, rev))
        verts.append(cur_v)
        used.add(k)
        cur_v = a if rev else b
        nxt = [j for j in by_vertex[cur_v] if j not in used]
        if not nxt:
            break
        k = nxt[0]
    if len(order) != n or cur_v != verts[0]:
        return None
    diags.append(make("GSL702", f"{where}: edges do not chain as [i, i+1]; re-chained by following endpoints", ()))
    return order, (None if verts == list(range(n)) else verts)


def _units(spec: dict) -> tuple[float, bool]:
    """(cm per specification unit, absolute curvature coordinates?) from `properties`."""
    props = spec.get("properties", {})
    if not isinstance(props, dict):
        raise _Unusable("GSL707", f"`properties` must be an object, found {_shown(props)}", ("properties",))
    units = props.get("units_in_meter", 100)
    lo, hi = UNITS_IN_METER_RANGE
    if isinstance(units, bool) or not isinstance(units, (int, float)) or not lo <= units <= hi:
        raise _Unusable("GSL707", f"units_in_meter must be a number in [{lo:g}, {hi:g}] (100: cm), "
                        f"found {_shown(units)}", ("properties", "units_in_meter"))
    coords = props.get("curvature_coords", "relative")
    if coords not in ("relative", "absolute") or not isinstance(coords, str):
        raise _Unusable("GSL707", f"curvature_coords must be \"relative\" or \"absolute\", found {_shown(coords)}",
                        ("properties", "curvature_coords"))
    return 100.0 / float(units), coords == "absolute"


def _out_of_range(where: str, verts, placement: Placement, edges, meta: Meta, path):
    """GSL706 unless every number the panel's text will hold is finite and within MAX_ABS_COORD
    (what the reader accepts: GSL409 beyond); arithmetic on huge inputs overflows to inf here."""
    k = meta.scale / meta.w_ref
    (tx, ty, tz), r = placement.translation, placement.rotation
    params = [x for e in edges if not isinstance(e, Line) for x in _parameters(e)]
    # the usual case first, in plain floats (a dozen NumPy calls cost more than the panel): `reach`
    # computed as below; within range, no sample is checked and the vertices are within it too
    xs, ys = verts.T.tolist()
    lo_x, lo_y, hi_x, hi_y = min(xs), min(ys), max(xs), max(ys)
    reach = (max(-min(lo_x, lo_y), max(hi_x, hi_y))
             + ((hi_x - lo_x) + (hi_y - lo_y)) * (1 + 2 * max(map(abs, params), default=0))) * meta.scale
    if reach <= MAX_ABS_COORD and all(abs(x) <= MAX_ABS_COORD for x in (tx * k, ty * k, tz, *r, *params)):
        return None
    n = len(verts)
    # a curve stays within (1 + 2·max |param|) chords of its start (Bézier hull, arc's circle):
    # only a garment that may reach past the text's range is sampled, as the text will hold it
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    chord = float((hi - lo).sum())  # (no chord is longer than the bounding box's width + height)
    reach = (max(-lo.min(), hi.max()) + chord * (1 + 2 * max(map(abs, params), default=0))) * meta.scale
    samples = [geometry.samples(e, verts[i], verts[(i + 1) % n], meta.samples).ravel() * meta.scale
               for i, e in enumerate(edges) if not isinstance(e, Line)] if not reach <= MAX_ABS_COORD else []
    values = np.concatenate([verts.ravel() * meta.scale, [tx * k, ty * k, tz], r, params, *samples])
    bad = np.flatnonzero(~(np.abs(values) <= MAX_ABS_COORD))  # (NaN compares false)
    if not len(bad):
        return None
    i = bad[0]
    what = next(w for w, end in (("vertex coordinate", verts.size), ("translation", verts.size + 3),
                                 ("rotation", verts.size + 6), ("curve parameter", verts.size + 6 + len(params)),
                                 ("curve sample", len(values))) if i < end)
    return _Unusable("GSL706", f"{where}: a {what} would be {values[i]:g} in the text "
                     f"(GSL holds |x| <= {MAX_ABS_COORD:g})", path)


def _panel(name: str, pv, unit: float, absolute: bool, meta: Meta, diags) -> tuple[Panel, dict]:
    """One IR panel and its edge map (source edge index → loop index); raises _Unusable."""
    where, path = f"panel {name!r}", ("pattern", "panels", name)
    _text(name, "panel name", path)
    if not isinstance(pv, dict):
        raise _Unusable("GSL705", f"{where} must be an object, found {_shown(pv)}", path)
    verts_v = pv.get("vertices")
    if not isinstance(verts_v, list) or not verts_v:
        raise _Unusable("GSL705", f"{where} `vertices` must be a non-empty array of [x, y], found {_shown(verts_v)}",
                        path + ("vertices",))
    # the usual case, checked at once (type and length passes in C); the loop below says what is wrong
    if {*map(type, verts_v)} == {list} and {*map(len, verts_v)} == {2} and \
            {*map(type, chain.from_iterable(verts_v))} <= _REAL_TYPES:
        try:
            raw = np.array(verts_v, float)
        except OverflowError:  # an integer beyond the double range
            raw = None
        if raw is not None and not np.isfinite(raw).all():
            raw = None
    else:
        raw = None
    if raw is None:
        raw = np.array([_numbers(v, 2, f"{where} vertex {i}", path + ("vertices", i)) for i, v in enumerate(verts_v)])
    raw *= unit
    points = raw.tolist()  # (a curve's end points, as the edge loop reads them: no NumPy row per edge)
    edges_v = pv.get("edges")
    ends = _endpoints(edges_v, len(raw), where, path + ("edges",))
    loop = _chain(ends, len(raw), where, diags)
    if loop is None:
        raise _Unusable("GSL705", f"{where}: its edges do not form one closed loop over its vertices",
                        path + ("edges",))
    order, vorder = loop
    edges, emap = [], {}
    for new_i, (src, rev) in enumerate(order):
        ev = edges_v[src]
        if "label" not in ev and "curvature" not in ev:  # an unlabelled line: nothing to check
            edges.append(_LINE)
            emap[src] = new_i
            continue
        epath, what = path + ("edges", src), f"{where} edge {src}"
        label = _optional(ev, "label", what, epath)
        label = None if label is None else _text(label, f"{what} label", epath + ("label",))
        cur = _optional(ev, "curvature", what, epath)
        if cur is None:
            e = Line(label)
        else:
            a, b = ends[src]
            e = _edge_from_curvature(cur, points[a], points[b], label, absolute, unit, what, epath + ("curvature",),
                                     diags)
        edges.append(geometry.reversed_edge(e) if rev else e)
        emap[src] = new_i
    t_v = _optional(pv, "translation", where, path, [0, 0, 0])
    tx, ty, tz = _plain_numbers(t_v, 3) or _numbers(t_v, 3, f"{where} translation", path + ("translation",))
    r_v = _optional(pv, "rotation", where, path, [0, 0, 0])
    r = tuple(_plain_numbers(r_v, 3) or _numbers(r_v, 3, f"{where} rotation", path + ("rotation",)))
    label = _optional(pv, "label", where, path)
    label = None if label is None else _text(label, f"{where} label", path + ("label",))
    # (raw is this panel's own array: no copy of it when the loop keeps the vertex order)
    verts, placement = raw if vorder is None else raw[vorder], Placement((tx * unit, ty * unit, tz * unit), r)
    problem = _out_of_range(where, verts, placement, edges, meta, path)
    if problem is not None:
        raise problem
    return Panel(name, verts, tuple(edges), placement, label), emap


def _stitch_ends(st, k: int) -> tuple[tuple[tuple[str, int], tuple[str, int]], bool]:
    """((panel, edge) of both ends, right_wrong) of a GarmentCode stitch; raises GSL708."""
    path = ("pattern", "stitches", k)
    a, b = st[:2] if type(st) is list and len(st) in (2, 3) else (None, None)
    pa, ea = (a.get("panel"), a.get("edge")) if type(a) is dict else (None, None)
    pb, eb = (b.get("panel"), b.get("edge")) if type(b) is dict else (None, None)
    if not (type(pa) is str and type(pb) is str and type(ea) is int and type(eb) is int
            and (len(st) == 2 or type(st[2]) is str)):
        raise _Unusable("GSL708", f"stitch {k} must be [{{\"panel\": name, \"edge\": index}}, {{...}}] "
                        f"(+ \"right_wrong\"), found {_shown(st)}", path)
    for panel in (pa, pb):
        if not panel.isascii():  # (the message only when it may be needed)
            _text(panel, f"stitch {k} panel", path)
    return ((pa, ea), (pb, eb)), len(st) == 3 and st[2] == "right_wrong"


def load_spec(data: bytes | str) -> tuple[Any, list[Diagnostic]]:
    """The JSON value of a specification's text, or None with the diagnostic why: too large
    (GSL009), not JSON or nested too deeply for json (GSL701). Integers beyond the double
    range read as ±inf, which the encoder reports (GSL706)."""
    if len(data) > MAX_DOCUMENT_BYTES:
        return None, [too_large(len(data))]
    try:
        return json.loads(data, parse_int=int_literal), []
    except (ValueError, RecursionError) as e:  # (UnicodeDecodeError is a ValueError)
        why = "it nests too deeply" if isinstance(e, RecursionError) else str(e)
        return None, [make("GSL701", f"cannot read a JSON specification: {why}", ())]


def read_spec(path) -> tuple[Any, list[Diagnostic]]:
    """`load_spec` of a file (GSL006 when it cannot be read; at most MAX_DOCUMENT_BYTES are)."""
    data, problem = read_bounded(path)
    spec, diags = (None, [problem]) if problem is not None else load_spec(data)
    return spec, [replace(d, file=str(path)) for d in diags]


def spec_to_garment(spec: Any, meta: Meta | None = None) -> tuple[Garment | None, list[Diagnostic]]:
    """Exact IR (cm) from a GarmentCode specification, with diagnostics for whatever was changed
    or dropped. Any error (a malformed, non-finite or out-of-range part: GSL008, GSL701,
    GSL705-GSL708) fails the whole garment: None comes back, with every error found."""
    g, diags = _garment(spec, meta)
    return (g.canonical() if g is not None else None), diags


def _garment(spec: Any, meta: Meta | None) -> tuple[Garment | None, list[Diagnostic]]:
    """spec_to_garment's garment before `canonical()` (panels in name order, stitches as listed)."""
    meta = meta or Meta()
    pattern = spec.get("pattern") if isinstance(spec, dict) else None
    panels_v = pattern.get("panels") if isinstance(pattern, dict) else None
    if not isinstance(panels_v, dict) or not panels_v:
        found = "pattern.panels" if isinstance(pattern, dict) else ("pattern" if isinstance(spec, dict) else "the file")
        return None, [make("GSL701", f"not a GarmentCode specification: {found} is not a non-empty object", ())]
    try:
        unit, absolute = _units(spec)
    except _Unusable as e:
        return None, [e.diagnostic]
    diags: list[Diagnostic] = []
    if absolute:
        diags.append(make("GSL704", "absolute curvature coordinates converted to relative", ()))
    panels, edge_maps, failed = [], {}, set()
    with np.errstate(over="ignore", invalid="ignore"):  # huge inputs overflow: _out_of_range says so
        for name in sorted(panels_v):
            try:
                panel, edge_maps[name] = _panel(name, panels_v[name], unit, absolute, meta, diags)
            except _Unusable as e:
                diags.append(e.diagnostic)
                failed.add(name)
                continue
            panels.append(panel)
    stitches_v = pattern.get("stitches", [])
    if not isinstance(stitches_v, list):
        diags.append(make("GSL708", f"pattern.stitches must be an array, found {_shown(stitches_v)}",
                          ("pattern", "stitches")))
        stitches_v = []
    stitches, used = [], set()
    for k, st in enumerate(stitches_v):
        try:
            ends, rw = _stitch_ends(st, k)
        except _Unusable as e:
            diags.append(e.diagnostic)
            continue
        if failed and any(p in failed for p, _ in ends):
            continue  # its panel's error is reported, and fails the garment
        try:  # (panel, loop index) pairs: EdgeRefs are made only for the stitches kept
            a, b = [(p, edge_maps[p][e]) for p, e in ends]
        except KeyError:
            missing = next(f"panel {p!r} edge {e}" for p, e in ends if e not in edge_maps.get(p, {}))
            diags.append(make("GSL703", f"stitch {k} dropped: {missing} does not exist", ("pattern", "stitches", k)))
            continue
        if a == b or a in used or b in used:
            diags.append(make("GSL703", f"stitch {k} dropped: it reuses an edge already stitched",
                              ("pattern", "stitches", k)))
            continue
        used.add(a)
        used.add(b)
        stitches.append(Stitch(EdgeRef(*a), EdgeRef(*b), rw))
    if has_errors(diags):
        return None, diags
    return Garment(tuple(panels), tuple(stitches), meta), diags


def encode(spec: Any, meta: Meta | None = None) -> tuple[Garment | None, list[Diagnostic]]:
    """Canonical, quantized IR of a GarmentCode spec (what `print_gsl` writes exactly)."""
    g, diags = _garment(spec, meta)  # (quantize canonicalizes: once is enough)
    return (quantize(g) if g is not None else None), diags


def _curvature(edge, p0, p1):
    if isinstance(edge, Quadratic):
        return {"type": "quadratic", "params": [list(edge.control)]}
    if isinstance(edge, Cubic):
        return {"type": "cubic", "params": [list(edge.control1), list(edge.control2)]}
    if isinstance(edge, Arc):
        chord = float(np.hypot(*(np.asarray(p1) - np.asarray(p0))))
        return {"type": "circle", "params": [geometry.radius_from_sagitta(edge.sagitta, chord),
                                             int(edge.large_arc), int(edge.right)]}
    return None


def garment_to_spec(g: Garment) -> dict:
    """A GarmentCode specification (cm, relative curvature, chained loops)."""
    panels = {}
    for p in g.panels:
        n = len(p.vertices)
        edges = []
        for i, e in enumerate(p.edges):
            ev: dict = {"endpoints": [i, (i + 1) % n]}
            cur = _curvature(e, p.vertices[i], p.vertices[(i + 1) % n])
            if cur is not None:
                ev["curvature"] = cur
            if e.label is not None:
                ev["label"] = e.label
            edges.append(ev)
        pv = {"translation": [float(x) for x in p.placement.translation],
              "rotation": [float(x) for x in p.placement.rotation],
              "vertices": p.vertices.tolist(), "edges": edges}
        if p.label is not None:
            pv["label"] = p.label
        panels[p.name] = pv
    stitches = []
    for s in g.stitches:
        st: list = [{"panel": s.a.panel, "edge": s.a.edge}, {"panel": s.b.panel, "edge": s.b.edge}]
        if s.right_wrong:
            st.append("right_wrong")
        stitches.append(st)
    return {
        "pattern": {"panels": panels, "stitches": stitches, "panel_order": [p.name for p in g.panels]},
        "parameters": {},
        "parameter_order": [],
        "properties": {"curvature_coords": "relative", "normalize_panel_translation": False,
                       "normalized_edge_loops": True, "units_in_meter": 100},
    }
