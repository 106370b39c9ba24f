"""Pattern edits on real shared garments: geometry changes exactly as specified, stitches stay
valid, output lints clean."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from gslc import geometry
from gslc.codec.garmentcode import encode
from gslc.document import print_gsl
from gslc.edit import EditError, _centroid2d, _world, apply_edits, curve, parse_edit, remove, scale, set_field, spread
from gslc.lint import lint_text
from gslc.quantize import quantize

from conftest import ROOT


@pytest.fixture(scope="module")
def sleeved(sampled_specs):
    """Real garments with sleeve panels."""
    out = []
    for name, spec in sampled_specs:
        g, _ = encode(spec)
        if sum("sleeve" in p.name for p in g.panels) >= 2:
            out.append(g)
    assert len(out) >= 10
    return out


def lints_clean(g):
    r = lint_text(print_gsl(quantize(g)))
    return not r.has_errors


def stitch_lengths(g):
    out = []
    for s in g.stitches:
        lens = []
        for r in (s.a, s.b):
            p = g.panel(r.panel)
            lens.append(geometry.length(p.edges[r.edge], *p.edge_endpoints(r.edge)))
        out.append(lens)
    return np.array(out)


def test_scale_all_panels(sleeved):
    for g in sleeved[:5]:
        g2, log = scale(g, 1.2)
        assert len(log) == len(g.panels)
        for a, b in zip(g.panels, g2.panels):
            ca, cb = _centroid2d(a), _centroid2d(b)
            assert np.allclose((b.vertices - cb), (a.vertices - ca) * 1.2)
        assert np.allclose(stitch_lengths(g2), stitch_lengths(g) * 1.2)
        assert lints_clean(g2)


def test_scale_per_axis_and_selection(sleeved):
    g = sleeved[0]
    g2, log = scale(g, 1.1, 0.9, "*sleeve*")
    for a, b in zip(g.panels, g2.panels):
        if "sleeve" in a.name:
            ext_a = a.vertices.max(0) - a.vertices.min(0)
            ext_b = b.vertices.max(0) - b.vertices.min(0)
            assert np.allclose(ext_b, ext_a * [1.1, 0.9])
        else:
            assert a == b


def test_curve_scales_the_offset_from_the_chord(sleeved):
    g = sleeved[0]
    g2, log = curve(g, factor=2.0)
    assert log
    for a, b in zip(g.panels, g2.panels):
        for i, (ea, eb) in enumerate(zip(a.edges, b.edges)):
            if ea.kind in ("quadratic", "cubic"):
                ca = geometry.control_points(ea, *a.edge_endpoints(i))
                cb = geometry.control_points(eb, *b.edge_endpoints(i))
                p0, p1 = a.edge_endpoints(i)
                d = (p1 - p0) / np.linalg.norm(p1 - p0)
                n = np.array([-d[1], d[0]])
                assert np.allclose((cb[1:-1] - p0) @ n, 2 * ((ca[1:-1] - p0) @ n))
                assert np.allclose((cb[1:-1] - p0) @ d, (ca[1:-1] - p0) @ d)
            elif ea.kind == "circle":
                assert eb.sagitta == pytest.approx(2 * ea.sagitta)
    assert lints_clean(g2)
    with pytest.raises(EditError):
        curve(g, factor=1.0, selector=g.panels[0].name, edges=[next(
            i for i, e in enumerate(g.panels[0].edges) if e.kind == "line")])


def test_remove_sleeves_reports_free_edges(sleeved):
    g = sleeved[0]
    g2, log = remove(g, "*sleeve*,*cuff*")  # cuffs hang from the sleeves: they go too
    assert not any("pieces" in line for line in log)
    assert all("sleeve" not in p.name for p in g2.panels)
    assert all("sleeve" not in s.a.panel and "sleeve" not in s.b.panel for s in g2.stitches)
    gone = {p.name for p in g.panels} - {p.name for p in g2.panels}
    n_cut = sum((s.a.panel in gone) != (s.b.panel in gone) for s in g.stitches)
    assert sum("is now free" in line for line in log) == n_cut > 0
    assert lints_clean(g2)


def test_remove_refuses_to_disconnect(sleeved):
    """Removing every torso panel leaves the two sleeves as separate pieces."""
    g = next(g for g in sleeved if any("torso" in p.name for p in g.panels)
             and any(p.name.startswith("left_sleeve") for p in g.panels)
             and any(p.name.startswith("right_sleeve") for p in g.panels))
    _, log = remove(g, "*torso*")
    assert any("pieces" in line for line in log)
    with pytest.raises(EditError, match="splits"):
        remove(g, "*torso*", refuse_disconnect=True)
    with pytest.raises(EditError, match="every panel"):
        remove(g, "*")


def test_spread_moves_left_and_right_sleeves_apart(sleeved):
    for g in sleeved[:5]:
        g2, log = spread(g, 10.0, "*sleeve*")
        for a, b in zip(g.panels, g2.panels):
            dx = b.placement.translation[0] - a.placement.translation[0]
            if "sleeve" in a.name:
                x = _world(a, _centroid2d(a)[None])[0][0]
                assert dx == pytest.approx(-10.0 if x < 0 else 10.0)
            else:
                assert dx == 0
        assert lints_clean(g2)


def test_set_in_document_units(sleeved):
    import json

    g = sleeved[0]
    name = g.panels[1].name
    g2, log = apply_edits(g, [parse_edit("set", f"panels[{name}].translation[0]=12.5")])
    assert g2.panel(name).placement.translation[0] == pytest.approx(12.5 * g.meta.w_ref / g.meta.scale)
    with pytest.raises(EditError):
        apply_edits(g, [parse_edit("set", "panels[nope].translation[0]=1")])
    with pytest.raises(EditError):
        apply_edits(g, [parse_edit("set", "panels[1].vertices=3")])  # leaves an invalid document
    with pytest.raises(EditError):
        set_field(json.loads(print_gsl(g)), "meta..x=1")


def test_cli_composes_edits(tmp_path, sleeved):
    src = tmp_path / "g.gsl.json"
    src.write_text(print_gsl(sleeved[0]))
    out = tmp_path / "e.gsl.json"
    r = subprocess.run([sys.executable, "-m", "gslc.cli", "edit", str(src), "--scale", "1.1", "--spread",
                        "10@*sleeve*", "--curve", "x1.2@*sleeve*", "-o", str(out)], capture_output=True, text=True,
                       cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "scaled panel" in r.stderr and "moved panel" in r.stderr
    assert not lint_text(out.read_text()).has_errors
    r = subprocess.run([sys.executable, "-m", "gslc.cli", "edit", str(src), "--remove", "nothing*", "-o",
                        str(tmp_path / "x.gsl.json")], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 1 and "matches no panel" in r.stderr and not (tmp_path / "x.gsl.json").exists()
