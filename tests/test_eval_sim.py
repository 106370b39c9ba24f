"""`gslc eval --sim` (issue 24): predictions and ground truths draped in batches, ground-truth
drapes cached by content, draping success conditioned on the ground truth draping, draped meshes
saved in the mirrored tree, a progress bar on a terminal.

Coarse and short on the CPU: at 4 cm, rand_P7BD4W1ARA settles by frame 167 and drapes; the
circle skirt rand_FPSMHLZATP needs 216 frames, so a 200-frame limit makes it fail
(static_equilibrium) — a ground truth that does not drape."""
from __future__ import annotations

import fcntl
import json
import os
import pty
import re
import struct
import subprocess
import sys
import termios
from dataclasses import replace

import pytest

from conftest import EXAMPLES, ROOT, read_pty

pytest.importorskip("warp")

DRAPES = EXAMPLES / "rand_P7BD4W1ARA.gsl.json"  # drapes in 167 frames at 4 cm
SLOW = EXAMPLES / "rand_FPSMHLZATP.gsl.json"  # not static by frame 200 at 4 cm
FAST = ["--sim", "--resolution", "4", "--frames", "200", "--batch", "4"]
BAR = re.compile(r"eval --sim:\s+\d+%\|.*\| *\d/3 \[.*failed to drape")


def eval_argv(pred, gt, *flags):
    return [sys.executable, "-m", "gslc", "eval", str(pred), str(gt), "--format", "json", "--per-garment", *flags]


def run_eval(pred, gt, *flags, env=None):
    r = subprocess.run(eval_argv(pred, gt, *flags), capture_output=True, text=True, cwd=ROOT,
                       env={**os.environ, **(env or {})})
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


@pytest.fixture(scope="module")
def pairs(tmp_path_factory):
    """x/a: a garment that drapes, predicted with a header error that repair rewrites away (so
    strict-unready, repaired-ready); x/b: an unreadable prediction of one that fails to drape;
    x/c: the one that drapes predicted for the one that fails (b's ground truth again: one drape)."""
    root = tmp_path_factory.mktemp("pairs")
    doc = json.loads(DRAPES.read_text())
    doc["meta"]["panel_count"] = 9
    for name, pred, gt in (("a", json.dumps(doc), DRAPES), ("b", "{", SLOW), ("c", DRAPES.read_text(), SLOW)):
        for side, text in (("pred", pred), ("gt", gt.read_text())):
            (root / side / "x").mkdir(parents=True, exist_ok=True)
            (root / side / "x" / f"{name}.gsl.json").write_text(text)
    return root


@pytest.fixture(scope="module")
def first(pairs):
    """The first eval, on a terminal (stderr a pty), with the default cache folder under
    $XDG_CACHE_HOME: (JSON output, what the terminal showed, the cache folder)."""
    xdg = pairs / "xdg"
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 160, 0, 0))
    proc = subprocess.Popen(eval_argv(pairs / "pred", pairs / "gt", *FAST), stdout=subprocess.PIPE,
                            stderr=follower, cwd=ROOT, env={**os.environ, "XDG_CACHE_HOME": str(xdg)})
    os.close(follower)
    terminal = read_pty(leader)
    out = proc.stdout.read()
    assert proc.wait() == 0, terminal[-3000:]
    return json.loads(out), terminal, xdg / "gslc" / "drapes"


def rows(out):
    return {g["name"]: g for g in out["garments"]}


def test_success_is_reported_overall_and_where_the_ground_truth_drapes(first):
    out, _, _ = first
    s, g = out["summary"], rows(out)
    assert "extra" not in s  # draping metrics sit beside the 2D ones
    assert set(g) == {"x/a", "x/c"} and s["garments"] == 2  # b's prediction cannot be read: no 2D scores
    assert (g["x/a"]["drape"], g["x/a"]["drape_gt"]) == ("success", "success")
    assert (g["x/c"]["drape"], g["x/c"]["drape_gt"]) == ("success", "static_equilibrium")
    assert (s["predictions"], s["draped"], s["gt_draped"], s["draped_where_gt_draped"]) == (3, 2, 1, 1)
    assert s["strict_ready"] == pytest.approx(100 / 3) and s["repaired_ready"] == pytest.approx(200 / 3)
    assert s["draping_success"] == pytest.approx(200 / 3)  # the unreadable prediction counts as failed
    assert s["draping_success_gt_draped"] == 100.0 and s["draping_success_gt_failed"] == 50.0
    assert s["gt_draping_success"] == pytest.approx(100 / 3)
    assert s["drape_labels"] == {"not_ready": 1, "success": 2}
    assert s["gt_drape_labels"] == {"static_equilibrium": 2, "success": 1}
    # the repaired prediction drapes as its ground truth; the summary's 3D Chamfer is over pairs that both drape
    assert g["x/a"]["chamfer_3d_mm"] == 0.0 and g["x/c"]["chamfer_3d_mm"] > 10
    assert s["chamfer_3d_pairs"] == 1 and s["chamfer_3d_mm"] == 0.0
    assert g["x/a"]["chamfer_mm"] == 0.0 and g["x/c"]["iou"] < 100  # the 2D metrics are still there


def test_first_eval_drapes_each_distinct_ground_truth_once_into_the_default_cache(first):
    out, _, cache = first
    assert out["summary"]["gt_drapes_from_cache"] == 0
    assert not any(g["drape_gt_cached"] for g in out["garments"])
    assert out["summary"]["drape_cache"] == str(cache)
    assert len(list(cache.glob("*.npz"))) == 2  # b's and c's ground truth are one garment: one drape
    assert not list(cache.glob(".*"))  # no temporary files left


def test_a_terminal_shows_the_drape_progress_bar(first):
    _, terminal, _ = first
    assert BAR.search(terminal), terminal[-3000:]


def test_second_eval_reads_the_ground_truths_from_the_cache(first, pairs, tmp_path):
    out1, _, cache = first
    before = {p.name: p.stat().st_mtime_ns for p in cache.glob("*.npz")}
    meshes = tmp_path / "meshes"
    out = run_eval(pairs / "pred", pairs / "gt", *FAST, "--cache", str(cache), "--save-meshes", str(meshes))
    assert out["summary"]["gt_drapes_from_cache"] == 3
    assert all(g["drape_gt_cached"] for g in out["garments"])
    assert {p.name: p.stat().st_mtime_ns for p in cache.glob("*.npz")} == before  # nothing re-draped or rewritten
    for key in ("draping_success", "draping_success_gt_draped", "gt_drape_labels", "chamfer_3d_mm"):
        assert out["summary"][key] == out1["summary"][key]
    # the meshes mirror the ground-truth tree; a cached ground truth's is the drape itself: the
    # same garment draped afresh as the prediction gives the same file
    written = sorted(p.relative_to(meshes).as_posix() for p in meshes.rglob("*") if p.is_file())
    assert written == ["x/a.gt.obj", "x/a.pred.obj", "x/b.gt.obj", "x/c.gt.obj", "x/c.pred.obj"]
    assert (meshes / "x/a.gt.obj").read_bytes() == (meshes / "x/a.pred.obj").read_bytes()
    assert (meshes / "x/b.gt.obj").read_bytes() == (meshes / "x/c.gt.obj").read_bytes()
    assert b"static_equilibrium after 200 frames" in (meshes / "x/b.gt.obj").read_bytes()[:300]


def test_a_changed_setting_misses_the_cache(first, pairs):
    _, _, cache = first
    flags = [f if f != "200" else "190" for f in FAST]  # another frame limit
    out = run_eval(pairs / "pred" / "x" / "a.gsl.json", pairs / "gt" / "x" / "a.gsl.json", *flags,
                   "--cache", str(cache))
    assert out["summary"]["gt_drapes_from_cache"] == 0 and out["summary"]["gt_draped"] == 1
    assert len(list(cache.glob("*.npz"))) == 3


def test_the_cache_key_changes_with_each_part():
    from gslc.document import print_gsl
    from gslc.metrics.drape import DRAPE_SOURCES, body_digest, drape_key
    from gslc.parse import read_file
    from gslc.sim import SimConfig, mannequin

    text = print_gsl(read_file(DRAPES).garment)
    body = mannequin()
    cfg = SimConfig()
    base = dict(gsl_text=text, body_hash=body_digest(body), resolution=1.0, config=cfg, max_frames=None, solver="s1")
    key = drape_key(**base)
    assert drape_key(**{**base, "max_frames": cfg.max_frames}) == key  # the default limit is the protocol's
    changed = [dict(gsl_text=print_gsl(read_file(SLOW).garment)),
               dict(body_hash=body_digest(replace(body, vertices=body.vertices * 1.01))),
               dict(resolution=2.0), dict(config=replace(cfg, substeps=20)), dict(config=cfg.with_physical_gravity()),
               dict(max_frames=100), dict(solver="s2")]
    keys = {drape_key(**{**base, **c}) for c in changed}
    assert len(keys) == len(changed) and key not in keys
    root = ROOT / "gslc"
    assert all((root / s).exists() for s in DRAPE_SOURCES)  # a renamed module would drop out of the version


def test_save_meshes_is_refused_without_sim_and_over_an_input_folder(pairs):
    for flags in (["--save-meshes", str(pairs / "out")], [*FAST, "--save-meshes", str(pairs / "gt")]):
        r = subprocess.run(eval_argv(pairs / "pred", pairs / "gt", *flags), capture_output=True, text=True, cwd=ROOT)
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        assert not (pairs / "out").exists()

