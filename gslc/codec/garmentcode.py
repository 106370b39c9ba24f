"""GarmentCode / GarmentCodeData sewing-pattern specifications ↔ IR.

`spec_to_garment` reads a `*_specification.json` value (any units, relative or legacy
absolute curvature, non-chained edge loops) into exact IR; `encode` quantizes it to what
canonical GSL holds. `garment_to_spec` writes a specification GarmentCode's loader accepts.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from .. import geometry
from ..diagnostics import Diagnostic, make
from ..ir import (Arc, Cubic, EdgeRef, Garment, Line, Meta, Panel, Placement, Quadratic, Stitch)
from ..quantize import quantize


def _rel_control(pt, p0, p1, absolute: bool):
    pt = np.asarray(pt, float)
    return geometry.to_relative(pt, p0, p1) if absolute else (float(pt[0]), float(pt[1]))


def _edge_from_curvature(cur, p0, p1, label, absolute: bool, unit: float, where, diags):
    """IR edge from a GarmentCode `curvature` value over the end points p0 → p1 (cm)."""
    if cur is None:
        return Line(label)
    if isinstance(cur, list):  # legacy: a single relative quadratic control point
        diags.append(make("GSL704", f"{where}: legacy `curvature: [u, v]` read as a quadratic control point", ()))
        return Quadratic(_rel_control(cur, p0, p1, absolute), label)
    kind = cur.get("type")
    params = cur.get("params")
    if kind == "quadratic":
        return Quadratic(_rel_control(params[0], p0, p1, absolute), label)
    if kind == "cubic":
        return Cubic(_rel_control(params[0], p0, p1, absolute), _rel_control(params[1], p0, p1, absolute), label)
    if kind == "circle":
        radius, large, right = params
        chord = float(np.hypot(*(p1 - p0)))
        s = geometry.sagitta_from_radius(float(radius) * unit, chord, bool(large))
        return Arc(s, s > 0.5, bool(right), label)
    raise ValueError(f"unknown curvature type {kind!r}")


def _chain(edges_v, n, where, diags):
    """Order edges into the loop v0 → v1 → ...; returns [(source index, reversed?)] and the
    vertex order, or None when the endpoints do not form one loop."""
    ends = [tuple(int(x) for x in e["endpoints"]) for e in edges_v]
    if all(ends[i] == (i, (i + 1) % n) for i in range(len(ends))) and len(ends) == n:
        return [(i, False) for i in range(n)], list(range(n))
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
    return order, verts


def spec_to_garment(spec: Any, meta: Meta | None = None) -> tuple[Garment | None, list[Diagnostic]]:
    """Exact IR (cm) from a GarmentCode specification; diagnostics for whatever was changed or
    dropped. Returns None with a GSL701/GSL705 error when the file cannot be read as a pattern."""
    diags: list[Diagnostic] = []
    try:
        pattern = spec["pattern"]
        panels_v = pattern["panels"]
        if not isinstance(panels_v, dict) or not panels_v:
            raise TypeError("pattern.panels must be a non-empty object")
    except (KeyError, TypeError) as e:
        return None, [make("GSL701", f"not a GarmentCode specification: {e}", ())]
    props = spec.get("properties") or {}
    unit = 100.0 / float(props.get("units_in_meter", 100) or 100)
    absolute = props.get("curvature_coords", "relative") == "absolute"
    if absolute:
        diags.append(make("GSL704", "absolute curvature coordinates converted to relative", ()))
    panels, edge_maps = [], {}
    for name in sorted(panels_v):
        pv = panels_v[name]
        where = f"panel {name!r}"
        try:
            verts = np.asarray(pv["vertices"], float).reshape(-1, 2) * unit
            edges_v = pv["edges"]
            chain = _chain(edges_v, len(verts), where, diags)
            if chain is None:
                raise ValueError("its edges do not form one closed loop over its vertices")
            order, vorder = chain
            verts = verts[vorder]
            n = len(verts)
            edges, emap = [], {}
            for new_i, (src, rev) in enumerate(order):
                ev = edges_v[src]
                a, b = ev["endpoints"]
                p0 = np.asarray(pv["vertices"][a], float) * unit
                p1 = np.asarray(pv["vertices"][b], float) * unit
                e = _edge_from_curvature(ev.get("curvature"), p0, p1, ev.get("label"), absolute, unit,
                                         f"{where} edge {src}", diags)
                edges.append(geometry.reversed_edge(e) if rev else e)
                emap[src] = new_i
            t = [float(x) * unit for x in pv.get("translation", (0, 0, 0))]
            r = [float(x) for x in pv.get("rotation", (0, 0, 0))]
            if len(t) != 3 or len(r) != 3 or n < 1 or not np.isfinite(verts).all():
                raise ValueError("bad translation, rotation or vertices")
        except (KeyError, TypeError, ValueError, IndexError) as e:
            diags.append(make("GSL705", f"{where} cannot be encoded: {e}", ()))
            continue
        panels.append(Panel(name, verts, tuple(edges), Placement(tuple(t), tuple(r)), pv.get("label")))
        edge_maps[name] = emap
    stitches, used = [], set()
    for k, st in enumerate(pattern.get("stitches", [])):
        try:
            refs = []
            for end in st[:2]:
                pname, e = end["panel"], int(end["edge"])
                if pname not in edge_maps or e not in edge_maps[pname]:
                    raise ValueError(f"panel {pname!r} edge {e} does not exist")
                refs.append(EdgeRef(pname, edge_maps[pname][e]))
            rw = len(st) > 2 and st[2] == "right_wrong"
        except (KeyError, TypeError, ValueError, IndexError) as e:
            diags.append(make("GSL703", f"stitch {k} dropped: {e}", ()))
            continue
        if refs[0] == refs[1] or refs[0] in used or refs[1] in used:
            diags.append(make("GSL703", f"stitch {k} dropped: it reuses an edge already stitched", ()))
            continue
        used.update(refs)
        stitches.append(Stitch(refs[0], refs[1], rw))
    if not panels:
        return None, diags + [make("GSL701", "no panel could be encoded", ())]
    return Garment(tuple(panels), tuple(stitches), meta or Meta()).canonical(), diags


def encode(spec: Any, meta: Meta | None = None) -> tuple[Garment | None, list[Diagnostic]]:
    """Canonical, quantized IR of a GarmentCode spec (what `print_gsl` writes exactly)."""
    g, diags = spec_to_garment(spec, meta)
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
