"""GarmentCode ↔ GSL on the shared specifications: fidelity bounds, legacy forms, repairs."""
from __future__ import annotations

import copy
import json
import re
import subprocess
import sys

import numpy as np

from gslc import geometry, parse, print_gsl
from gslc.codec.fidelity import roundtrip
from gslc.codec.garmentcode import encode, garment_to_spec, spec_to_garment
from gslc.ir import Meta


def _codes(diags):
    return [d.code for d in diags]


def test_roundtrip_fidelity_on_every_shared_spec(all_specs):
    assert len(all_specs) == 164
    worst = dict(vertex=0.0, curve=0.0, translation=0.0, rotation=0.0, control=0.0)
    for name, spec in all_specs:
        f = roundtrip(spec, name)
        assert f.stitches_equal and f.types_equal and f.labels_equal, name
        worst["vertex"] = max(worst["vertex"], f.vertex_max_mm)
        worst["curve"] = max(worst["curve"], f.curve_max_mm)
        worst["translation"] = max(worst["translation"], f.translation_max_mm)
        worst["rotation"] = max(worst["rotation"], f.rotation_max_deg)
    # documented bounds (docs/GSL.md): 0.005/σ cm per vertex coordinate
    assert worst["vertex"] <= 0.0201
    assert worst["curve"] <= 0.1
    assert worst["translation"] <= 1.0
    assert worst["rotation"] <= 0.005 + 1e-9
    assert worst["curve"] > 0  # the comparison really measures something


def test_all_edge_types_present(all_specs):
    kinds = set()
    for _, spec in all_specs:
        g, _ = encode(spec)
        kinds |= {e.kind for p in g.panels for e in p.edges}
    assert kinds == {"line", "quadratic", "cubic", "circle"}


def test_encode_is_a_fixed_point_after_the_first_encode(sampled_specs):
    for name, spec in sampled_specs[:40]:
        g1, _ = encode(spec)
        g2, _ = encode(garment_to_spec(g1))
        assert print_gsl(g2) == print_gsl(g1), name


def test_decoded_spec_is_plain_garmentcode(pattern_specs):
    for name, spec in pattern_specs:
        out = garment_to_spec(encode(spec)[0])
        assert set(out["pattern"]) == {"panels", "stitches", "panel_order"}
        assert out["properties"]["units_in_meter"] == 100
        for p in out["pattern"]["panels"].values():
            n = len(p["vertices"])
            assert [e["endpoints"] for e in p["edges"]] == [[i, (i + 1) % n] for i in range(n)]
            for e in p["edges"]:
                if "curvature" in e and e["curvature"]["type"] == "circle":
                    r, large, right = e["curvature"]["params"]
                    assert large in (0, 1) and right in (0, 1) and r > 0


def _same_geometry(g1, g2, tol=1e-6):
    assert [p.name for p in g1.panels] == [p.name for p in g2.panels]
    for a, b in zip(g1.panels, g2.panels):
        assert np.abs(a.vertices - b.vertices).max() < tol
        assert np.allclose(a.placement.translation, b.placement.translation, atol=tol)
        for i, (ea, eb) in enumerate(zip(a.edges, b.edges)):
            assert ea.kind == eb.kind and ea.label == eb.label
            assert geometry.max_deviation(ea, *a.edge_endpoints(i), eb, *b.edge_endpoints(i)) < 1e-4
    assert g1.stitches == g2.stitches


def _spec_with_curves(specs):
    for name, spec in specs:
        kinds = {e.get("curvature", {}).get("type") for p in spec["pattern"]["panels"].values()
                 for e in p["edges"] if isinstance(e.get("curvature"), dict)}
        if {"quadratic", "cubic", "circle"} <= kinds:
            return copy.deepcopy(spec)
    raise AssertionError("no spec with all curve types")


def test_other_units(all_specs):
    spec = _spec_with_curves(all_specs)
    ref, _ = spec_to_garment(spec)
    mm = copy.deepcopy(spec)
    mm["properties"]["units_in_meter"] = 1000
    for p in mm["pattern"]["panels"].values():
        p["vertices"] = [[x * 10 for x in v] for v in p["vertices"]]
        p["translation"] = [x * 10 for x in p["translation"]]
        for e in p["edges"]:
            c = e.get("curvature")
            if isinstance(c, dict) and c["type"] == "circle":
                c["params"][0] *= 10
    _same_geometry(ref, spec_to_garment(mm)[0])


def test_legacy_curvature_and_absolute_coordinates(all_specs):
    spec = _spec_with_curves(all_specs)
    ref, _ = spec_to_garment(spec)
    legacy = copy.deepcopy(spec)
    for p in legacy["pattern"]["panels"].values():
        for e in p["edges"]:
            c = e.get("curvature")
            if isinstance(c, dict) and c["type"] == "quadratic":
                e["curvature"] = list(c["params"][0])
    g, diags = spec_to_garment(legacy)
    assert "GSL704" in _codes(diags)
    _same_geometry(ref, g)
    absolute = copy.deepcopy(spec)
    absolute["properties"]["curvature_coords"] = "absolute"
    for p in absolute["pattern"]["panels"].values():
        v = np.asarray(p["vertices"], float)
        for e in p["edges"]:
            c = e.get("curvature")
            if isinstance(c, dict) and c["type"] in ("quadratic", "cubic"):
                p0, p1 = v[e["endpoints"][0]], v[e["endpoints"][1]]
                c["params"] = [geometry.to_absolute(q, p0, p1).tolist() for q in c["params"]]
    g, diags = spec_to_garment(absolute)
    assert "GSL704" in _codes(diags)
    _same_geometry(ref, g)


def test_non_chained_edges_are_rechained(all_specs):
    spec = _spec_with_curves(all_specs)
    ref, _ = spec_to_garment(spec)
    shuffled = copy.deepcopy(spec)
    name = next(n for n, p in shuffled["pattern"]["panels"].items()
                if any(isinstance(e.get("curvature"), dict) for e in p["edges"]))
    panel = shuffled["pattern"]["panels"][name]
    edges = panel["edges"]
    # reverse every curved edge (same curve, other direction) and rotate the edge list by 2
    for e in edges:
        c = e.get("curvature")
        if isinstance(c, dict):
            e["endpoints"] = e["endpoints"][::-1]
            if c["type"] == "quadratic":
                u, v = c["params"][0]
                c["params"] = [[1 - u, -v]]
            elif c["type"] == "cubic":
                (u1, v1), (u2, v2) = c["params"]
                c["params"] = [[1 - u2, -v2], [1 - u1, -v1]]
            else:
                c["params"][2] = 1 - c["params"][2]
    k = 2
    order = list(range(len(edges)))[k:] + list(range(len(edges)))[:k]
    panel["edges"] = [edges[i] for i in order]
    new_index = {old: new for new, old in enumerate(order)}
    for st in shuffled["pattern"]["stitches"]:
        for end in st[:2]:
            if end["panel"] == name:
                end["edge"] = new_index[end["edge"]]
    g, diags = spec_to_garment(shuffled)
    assert "GSL702" in _codes(diags)
    _same_geometry(ref, g)


def test_bad_stitch_references_are_dropped_and_reported(all_specs):
    spec = copy.deepcopy(all_specs[0][1])
    n = len(spec["pattern"]["stitches"])
    spec["pattern"]["stitches"].append([{"panel": "no_such_panel", "edge": 0}, spec["pattern"]["stitches"][0][1]])
    spec["pattern"]["stitches"].append([{"panel": spec["pattern"]["stitches"][0][0]["panel"], "edge": 999},
                                        {"panel": spec["pattern"]["stitches"][0][0]["panel"], "edge": 0}])
    spec["pattern"]["stitches"].append(copy.deepcopy(spec["pattern"]["stitches"][0]))  # edge reused
    g, diags = encode(spec)
    assert _codes(diags).count("GSL703") == 3
    assert len(g.stitches) == n


def test_not_a_spec():
    for bad in ({}, {"pattern": {}}, {"pattern": {"panels": []}}, [1, 2]):
        g, diags = encode(bad)
        assert g is None and diags[-1].code == "GSL701"


def test_corrupt_parameters_fall_back_to_samples_with_measured_error(all_specs):
    """Delete the params of every curved edge: the decoder fits them to the samples."""
    worst = 0.0
    for name, spec in all_specs[:30]:
        g, _ = encode(spec)
        doc = json.loads(print_gsl(g))
        n_curved = 0
        for p in doc["panels"]:
            for e in p["edges"]:
                if e["type"] != "line":
                    e["params"] = ["corrupt"] if n_curved % 2 else e.pop("params") and None
                    if e["params"] is None:
                        del e["params"]
                    n_curved += 1
        r = parse(json.dumps(doc))
        assert r.garment is not None
        assert sum(d.code == "GSL209" for d in r.diagnostics) == n_curved
        for a, b in zip(g.panels, r.garment.panels):
            for i, (ea, eb) in enumerate(zip(a.edges, b.edges)):
                assert ea.kind == eb.kind
                if ea.kind != "line":
                    worst = max(worst, geometry.max_deviation(ea, *a.edge_endpoints(i), eb, *b.edge_endpoints(i)))
    assert 0 < worst < 0.05  # cm: documented in docs/GSL.md (samples are quantized to 0.004 cm)


def test_cli_encode_decode_folder(tmp_path, shared_dir):
    src = shared_dir / "patterns"
    gslc = [sys.executable, "-m", "gslc.cli"]
    r = subprocess.run(gslc + ["encode", str(src), "-o", str(tmp_path / "enc")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "4 input(s): 4 written, 0 failed" in r.stderr and "garments/s" in r.stderr
    docs = sorted((tmp_path / "enc").glob("*.gsl.json"))
    assert len(docs) == 4
    r = subprocess.run(gslc + ["decode", str(tmp_path / "enc"), "-o", str(tmp_path / "dec")], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    decoded = sorted((tmp_path / "dec").glob("*_specification.json"))
    assert [d.name for d in decoded] == sorted(p.name for p in src.glob("*_specification.json"))
    r = subprocess.run(gslc + ["roundtrip", str(src)], capture_output=True, text=True)
    assert r.returncode == 0 and "stitch sets equal 4/4" in r.stdout


def test_cli_encode_bad_input(tmp_path):
    bad = tmp_path / "x_specification.json"
    bad.write_text("{not json")
    r = subprocess.run([sys.executable, "-m", "gslc.cli", "encode", str(bad), "-o", str(tmp_path / "o.gsl.json")],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "GSL701" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "o.gsl.json").exists()
    r = subprocess.run([sys.executable, "-m", "gslc.cli", "encode", str(tmp_path / "missing")], capture_output=True,
                       text=True)
    assert r.returncode == 2


def test_scale_and_samples_options(all_specs):
    name, spec = all_specs[0]
    g, _ = encode(spec, Meta(scale=4.0, samples=5))
    text = print_gsl(g)
    r = parse(text)
    assert r.ok and r.garment.meta.samples == 5 and r.garment.meta.scale == 4.0
    doc = json.loads(text)
    for p in doc["panels"]:
        for e in p["edges"]:
            assert len(e.get("samples", [0] * 5)) == 5


# ------------------------------------------------------------------ no wrong input accepted (issue 28)

def _first(spec):
    """(name, panel) of the spec's first panel in name order with a curved edge."""
    panels = spec["pattern"]["panels"]
    name = next(n for n in sorted(panels) if any("curvature" in e for e in panels[n]["edges"]))
    return name, panels[name]


def _malformed(spec):
    """(what, corrupted spec, the code it must fail with) for each class of wrong input."""
    name, panel = _first(spec)
    curved = next(i for i, e in enumerate(panel["edges"]) if "curvature" in e)
    cases = []

    def case(what, code, change):
        s = copy.deepcopy(spec)
        change(s, s["pattern"]["panels"][name])
        cases.append((what, s, code))

    case("vertex NaN", "GSL706", lambda s, p: p["vertices"][0].__setitem__(0, float("nan")))
    case("translation inf", "GSL706", lambda s, p: p["translation"].__setitem__(1, float("-inf")))
    case("rotation beyond the double range", "GSL706", lambda s, p: p["rotation"].__setitem__(2, 10 ** 400))
    case("vertex beyond the text's range", "GSL706", lambda s, p: p["vertices"][1].__setitem__(1, 1e300))
    case("a curve reaching past the text's range", "GSL706",
         lambda s, p: p["edges"][curved].__setitem__("curvature", {"type": "quadratic", "params": [[0.5, 9e5]]}))
    case("vertex a numeric string", "GSL705", lambda s, p: p["vertices"][0].__setitem__(0, "12.5"))
    case("vertex a boolean", "GSL705", lambda s, p: p["vertices"][0].__setitem__(1, True))
    case("no vertices", "GSL705", lambda s, p: p.__setitem__("vertices", []))
    case("endpoints a string", "GSL705", lambda s, p: p["edges"][0].__setitem__("endpoints", "0-1"))
    case("endpoint past the vertices", "GSL705", lambda s, p: p["edges"][0].__setitem__("endpoints", [0, 999]))
    # values equal to the right indices, of the wrong type (the in-order check compares lists)
    case("endpoint a float", "GSL705", lambda s, p: p["edges"][0].__setitem__("endpoints", [0.0, 1]))
    case("endpoints booleans", "GSL705", lambda s, p: p["edges"][0].__setitem__("endpoints", [False, True]))
    case("vertex a list of three", "GSL705", lambda s, p: p["vertices"][0].append(0.0))
    case("curvature a number", "GSL705", lambda s, p: p["edges"][curved].__setitem__("curvature", 3))
    case("curvature null", "GSL705", lambda s, p: p["edges"][curved].__setitem__("curvature", None))
    case("curvature type a list", "GSL705", lambda s, p: p["edges"][curved]["curvature"].__setitem__("type", []))
    case("curvature params a string", "GSL705",
         lambda s, p: p["edges"][curved]["curvature"].__setitem__("params", "x"))
    case("label a number", "GSL705", lambda s, p: p.__setitem__("label", 7))
    case("label a lone surrogate", "GSL008", lambda s, p: p["edges"][0].__setitem__("label", "\ud800"))
    case("translation of 2", "GSL705", lambda s, p: p.__setitem__("translation", [0, 0]))
    case("properties a string", "GSL707", lambda s, p: s.__setitem__("properties", "cm"))
    for units in (0, -100, float("nan"), 1e12, "100", None, True):
        case(f"units_in_meter {units!r}", "GSL707",
             lambda s, p, u=units: s["properties"].__setitem__("units_in_meter", u))
    case("curvature_coords unknown", "GSL707", lambda s, p: s["properties"].__setitem__("curvature_coords", "polar"))
    case("stitches an object", "GSL708", lambda s, p: s["pattern"].__setitem__("stitches", {}))
    case("stitch of one end", "GSL708",
         lambda s, p: s["pattern"]["stitches"].__setitem__(0, s["pattern"]["stitches"][0][:1]))
    case("stitch edge a string", "GSL708", lambda s, p: s["pattern"]["stitches"][0][0].__setitem__("edge", "3"))
    case("stitch edge inf", "GSL708", lambda s, p: s["pattern"]["stitches"][0][1].__setitem__("edge", float("inf")))
    return cases


def test_malformed_specs_fail_with_their_code(all_specs):
    for spec_name, spec in all_specs[:3]:
        for what, bad, code in _malformed(spec):
            g, diags = encode(json.loads(json.dumps(bad)) if code != "GSL706" else bad)
            assert g is None, (spec_name, what)
            assert code in _codes(diags), (spec_name, what, [(d.code, d.message) for d in diags])
            # a failed panel's own stitches are not reported again as dropped references
            assert "GSL703" not in _codes(diags), (spec_name, what)


def _shape(v):
    """A JSON value's type structure (an integer is a number)."""
    if isinstance(v, list):
        return tuple(map(_shape, v))
    if isinstance(v, dict):
        return tuple(sorted((k, _shape(x)) for k, x in v.items()))
    return "number" if type(v) in (int, float) else type(v).__name__


def test_every_field_of_a_spec_given_every_other_type(all_specs):
    """Each field the encoder reads, given each other JSON type (null included), fails the
    garment with a GSL7xx (or GSL008) error; fields GarmentCode keeps for itself are ignored."""
    from gslc.testing.hostile import fields

    ignored = {"parameters", "parameter_order", "panel_order", "normalize_panel_translation", "normalized_edge_loops"}
    others = [None, True, "x", "12.5", [], {}, 1.5, 7, [[1, 2]]]
    spec = copy.deepcopy(all_specs[0][1])
    name, _ = _first(spec)
    spec["pattern"]["panels"] = {name: spec["pattern"]["panels"][name]}  # one panel: fewer fields
    spec["pattern"]["stitches"] = [s for s in spec["pattern"]["stitches"] if {e["panel"] for e in s[:2]} == {name}][:2]
    assert encode(spec)[1] == [] and spec["pattern"]["stitches"]
    paths = []

    def walk(node, path):
        for container, key in fields(node):
            if container is node:
                paths.append(path + (key,))
                walk(container[key], path + (key,))

    walk(spec, ())
    tried = 0
    for path in paths:
        if set(path) & ignored:
            continue
        for v in others:
            bad = copy.deepcopy(spec)
            node = bad
            for k in path[:-1]:
                node = node[k]
            old = node[path[-1]]
            if _shape(v) == _shape(old) or (not v and type(v) is type(old)):  # another value of the type
                continue
            if isinstance(old, int) and old in (0, 1) and v is True and path[-2] == "params":
                continue  # a circle's flags: 0/1 or a boolean
            node[path[-1]] = v
            g, diags = encode(bad)
            tried += 1
            assert g is None and any(d.code.startswith("GSL7") or d.code == "GSL008" for d in diags), (path, v)
    assert tried > 300


def test_units_in_meter_in_range_still_encode(all_specs):
    ref, _ = spec_to_garment(all_specs[0][1])
    for units, factor in ((1, 100.0), (1000, 0.1), (10_000, 0.01)):
        spec = copy.deepcopy(all_specs[0][1])
        spec["properties"]["units_in_meter"] = units
        g, diags = spec_to_garment(spec)
        assert g is not None and not diags
        assert np.allclose(g.panels[0].vertices, ref.panels[0].vertices * factor)


def test_cli_encode_refuses_malformed_specs_and_writes_nothing(tmp_path, all_specs):
    from gslc.codec.garmentcode import read_spec

    cases = {what: bad for what, bad, _ in _malformed(all_specs[0][1])}
    src = tmp_path / "in"
    src.mkdir()
    for i, what in enumerate(("vertex NaN", "units_in_meter -100", "stitch edge a string", "label a lone surrogate")):
        (src / f"bad{i}_specification.json").write_text(json.dumps(cases[what]))
    (src / "deep_specification.json").write_text('{"pattern": {"panels": ' + "[" * 100_000 + "]" * 100_000 + "}}")
    (src / "huge_specification.json").write_text(  # a first translation coordinate of 5,000 digits
        re.sub(r'"translation": \[[^,]+', '"translation": [' + "9" * 5000, json.dumps(all_specs[0][1]), count=1))
    r = subprocess.run([sys.executable, "-m", "gslc.cli", "encode", str(src), "-o", str(tmp_path / "out")],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert "0 written, 6 failed" in r.stderr, r.stderr
    for code in ("GSL706", "GSL707", "GSL708", "GSL008"):
        assert f"error[{code}]" in r.stderr
    assert not list(tmp_path.glob("out/**/*.gsl.json"))
    # read from a file the way `gslc encode` should: deep nesting and huge integers are diagnostics
    assert [d.code for d in read_spec(src / "deep_specification.json")[1]] == ["GSL701"]
    spec, diags = read_spec(src / "huge_specification.json")
    assert diags == [] and "GSL706" in _codes(encode(spec)[1])
