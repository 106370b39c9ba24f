"""Evaluation metrics: exact on known cases, invariant where they must be, on real garments."""
from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from gslc.codec.garmentcode import encode
from gslc.document import print_gsl
from gslc.ir import EdgeRef, Garment, Line, Panel, Placement, Stitch
from gslc.metrics import evaluate

from conftest import ROOT


@pytest.fixture(scope="module")
def garments(sampled_specs):
    """A few real garments of different kinds (every 20th sampled spec)."""
    return [encode(spec)[0] for _, spec in sampled_specs[::20]]


def rotate_origin(p: Panel, k: int) -> Panel:
    return replace(p, vertices=np.roll(p.vertices, -k, axis=0), edges=p.edges[k:] + p.edges[:k])


def rotate_origins(g: Garment, k: int) -> Garment:
    panels = tuple(rotate_origin(p, k % len(p.vertices)) for p in g.panels)
    n = {p.name: len(p.vertices) for p in g.panels}

    def ref(r):
        return EdgeRef(r.panel, (r.edge - k % n[r.panel]) % n[r.panel])

    return replace(g, panels=panels, stitches=tuple(Stitch(ref(s.a), ref(s.b), s.right_wrong) for s in g.stitches))


def test_identical_garments(garments):
    for g in garments:
        s = evaluate(g, g)
        assert s.chamfer_mm == 0.0
        assert s.iou == pytest.approx(100.0, abs=1e-9)
        assert s.stitch_accuracy == 100.0 and s.stitch_f1 == 100.0
        assert s.placement_error_mm == 0.0 and s.panel_count_correct


def test_order_names_and_loop_origin_do_not_matter(garments):
    for g in garments:
        ref = evaluate(g, g)
        renamed = Garment(tuple(replace(p, name=f"p{len(g.panels) - i:02d}") for i, p in enumerate(g.panels)),
                          tuple(Stitch(EdgeRef(f"p{len(g.panels) - [q.name for q in g.panels].index(s.a.panel):02d}", s.a.edge),
                                       EdgeRef(f"p{len(g.panels) - [q.name for q in g.panels].index(s.b.panel):02d}", s.b.edge),
                                       s.right_wrong) for s in g.stitches), g.meta)
        shuffled = replace(renamed, panels=tuple(reversed(renamed.panels)))
        for pred in (shuffled, rotate_origins(g, 2)):
            s = evaluate(pred, g)
            assert s.chamfer_mm == pytest.approx(ref.chamfer_mm, abs=1e-9)
            assert s.iou == pytest.approx(ref.iou, abs=1e-6)
            assert s.stitch_accuracy == 100.0


def test_in_plane_translation_is_placement_error_not_shape_error(garments):
    g = garments[0]
    d = 3.0  # cm
    moved = replace(g, panels=tuple(
        replace(p, vertices=p.vertices + [1.0, -2.0],
                placement=Placement((p.placement.translation[0] + d, *p.placement.translation[1:]),
                                    p.placement.rotation)) for p in g.panels))
    s = evaluate(moved, g)
    assert s.chamfer_mm == pytest.approx(0.0, abs=1e-6)
    assert s.iou == pytest.approx(100.0, abs=1e-6)
    assert s.placement_error_mm == pytest.approx(d * 10)


def square(a: float, name="sq") -> Panel:
    h = a / 2
    return Panel(name, [[-h, -h], [h, -h], [h, h], [-h, h]], (Line(),) * 4)


def test_scaled_square_has_the_closed_form_chamfer():
    a, s = 20.0, 1.2  # cm, scale
    c = (s - 1) * a / 2
    # original → scaled: every boundary point is c away; scaled → original: on each half edge
    # (length s·a/2), c over a/2 and sqrt(u² + c²) for u in [0, c] beyond the corner
    mean_ab = c
    mean_ba = (c * a / 2 + c * c / 2 * (math.sqrt(2) + math.log(1 + math.sqrt(2)))) / (s * a / 2)
    expected_mm = (mean_ab + mean_ba) / 2 * 10
    got = evaluate(Garment((square(a * s),)), Garment((square(a),)))
    assert got.chamfer_mm == pytest.approx(expected_mm, rel=1e-3)
    assert got.iou == pytest.approx(100 / s ** 2, rel=1e-4)


def test_metrics_respond_to_noise_and_dropped_stitches(garments):
    rng = np.random.default_rng(0)
    g = garments[1]
    prev = 0.0
    for sigma_mm in (1, 5, 10):
        noisy = replace(g, panels=tuple(replace(p, vertices=p.vertices + rng.normal(0, sigma_mm / 10, p.vertices.shape))
                                        for p in g.panels))
        s = evaluate(noisy, g)
        assert s.chamfer_mm > prev
        assert s.iou < 100
        prev = s.chamfer_mm
    k = 3
    dropped = replace(g, stitches=g.stitches[k:])
    s = evaluate(dropped, g)
    assert s.stitch_accuracy == pytest.approx((len(g.stitches) - k) / len(g.stitches) * 100)
    assert s.stitch_precision == 100.0


def test_missing_panel_is_penalized(garments):
    g = garments[2]
    name = g.panels[0].name
    pred = replace(g, panels=g.panels[1:], stitches=tuple(s for s in g.stitches if name not in (s.a.panel, s.b.panel)))
    s = evaluate(pred, g)
    assert not s.panel_count_correct and s.matched == len(g.panels) - 1
    assert s.chamfer_mm > 0 and s.iou < 100 and s.stitch_accuracy < 100


def test_cli_eval_folders(tmp_path, sampled_specs):
    gt, pred = tmp_path / "gt", tmp_path / "pred"
    gt.mkdir(); pred.mkdir()
    for name, spec in sampled_specs[:5]:
        text = print_gsl(encode(spec)[0])
        (gt / f"{name}.gsl.json").write_text(text)
        (pred / f"{name}.gsl.json").write_text(text)
    (pred / "broken.gsl.json").write_text("{")
    r = subprocess.run([sys.executable, "-m", "gslc.cli", "eval", str(pred), str(gt), "--format", "json",
                        "--per-garment"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    import json
    out = json.loads(r.stdout)
    assert out["summary"]["garments"] == 5 and out["summary"]["chamfer_mm"] == 0.0
    assert out["summary"]["stitch_accuracy"] == 100.0 and len(out["garments"]) == 5
    r = subprocess.run([sys.executable, "-m", "gslc.cli", "eval", str(pred), str(gt)], capture_output=True, text=True,
                       cwd=ROOT)
    assert "2D Chamfer" in r.stdout and r.returncode == 0


def test_chamfer_3d_on_a_mesh_and_its_offset_copy():
    import trimesh

    from gslc.metrics import chamfer_3d, draping_success

    box = trimesh.creation.box((30.0, 40.0, 20.0))
    assert chamfer_3d(box.vertices, box.faces, box.vertices, box.faces) == pytest.approx(0.0, abs=1.5)
    moved = box.vertices + [0.0, 0.0, 0.5]  # 5 mm along z: nearest distances ≈ 5 mm on the x/y faces
    d = chamfer_3d(box.vertices, box.faces, moved, box.faces)
    assert 1.0 < d < 5.0
    far = box.vertices + [0.0, 0.0, 100.0]
    assert chamfer_3d(box.vertices, box.faces, far, box.faces) > 500
    assert draping_success(["success", None, "static_equilibrium", "success"]) == 75.0
