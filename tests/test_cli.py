"""`gslc lint` and `gslc fmt` through the command line, and the diagnostics reference."""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path


from gslc.diagnostics import CODES, render_markdown

from conftest import ROOT, example_paths

EXAMPLE = next(p for p in example_paths() if '"type": "cubic"' in p.read_text())


def gslc(*args, stdin=None):
    return subprocess.run([sys.executable, "-m", "gslc.cli", *map(str, args)], capture_output=True, text=True,
                          input=stdin, cwd=ROOT)


def broken_copy(tmp_path: Path) -> Path:
    doc = json.loads(EXAMPLE.read_text())
    doc["stitches"][0]["to_panel_id"] = 42
    doc["panels"][0]["edges"][0]["type"] = "spline"
    p = tmp_path / "broken.gsl.json"
    p.write_text(json.dumps(doc, indent=2))
    return p


def test_lint_clean_example():
    r = gslc("lint", EXAMPLE)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 error(s)" in r.stderr


def test_lint_reports_rustc_style(tmp_path):
    p = broken_copy(tmp_path)
    r = gslc("lint", p)
    assert r.returncode == 1
    lines = r.stdout.splitlines()
    heads = [l for l in lines if re.match(rf"{re.escape(str(p))}:\d+:\d+: error\[GSL\d{{3}}\]: ", l)]
    assert {h.split("[")[1][:6] for h in heads} >= {"GSL105"}
    assert any(l.strip().startswith("help:") for l in lines)
    assert any(set(l.strip()) <= {"|", "^", " "} and "^" in l for l in lines)  # caret under the span


def test_lint_json_and_sarif(tmp_path):
    p = broken_copy(tmp_path)
    r = gslc("lint", "--format", "json", p)
    assert r.returncode == 1
    diags = json.loads(r.stdout)
    assert diags and all(d["code"] in CODES and d["span"]["line"] >= 1 for d in diags)
    r = gslc("lint", "--format", "sarif", p)
    sarif = json.loads(r.stdout)
    assert sarif["version"] == "2.1.0"
    res = sarif["runs"][0]["results"]
    assert res and res[0]["locations"][0]["physicalLocation"]["region"]["startLine"] >= 1
    assert {x["id"] for x in sarif["runs"][0]["tool"]["driver"]["rules"]} == {d["ruleId"] for d in res}


def test_lint_exit_codes(tmp_path):
    assert gslc("lint", tmp_path / "missing.gsl.json").returncode == 2
    assert gslc("lint").returncode == 2
    (tmp_path / "t.gsl.json").write_text('{"meta": ')
    r = gslc("lint", tmp_path / "t.gsl.json")
    assert r.returncode == 1 and "GSL002" in r.stdout and "Traceback" not in r.stderr
    r = gslc("lint", "-", stdin=EXAMPLE.read_text())
    assert r.returncode == 0


def test_fmt_rewrites_other_spellings_to_canonical(tmp_path):
    canonical = EXAMPLE.read_text()
    doc = json.loads(canonical)
    doc["panels"][0]["translation"][0] += 0.0012345  # more decimals: rounded away
    doc = {"stitches": doc["stitches"], "panels": doc["panels"], "meta": doc["meta"]}
    p = tmp_path / "x.gsl.json"
    p.write_text(json.dumps(doc, indent=4, sort_keys=True))
    r = gslc("fmt", "--check", p)
    assert r.returncode == 1 and "would reformat" in r.stdout
    r = gslc("fmt", p)
    assert r.returncode == 0, r.stderr
    assert p.read_text() == canonical
    assert gslc("fmt", "--check", p).returncode == 0


def test_fmt_canonical_is_byte_identical_and_idempotent(tmp_path):
    p = tmp_path / "c.gsl.json"
    p.write_bytes(EXAMPLE.read_bytes())
    assert gslc("fmt", p).returncode == 0
    assert p.read_bytes() == EXAMPLE.read_bytes()
    r = gslc("fmt", "--compact", "-", stdin=EXAMPLE.read_text())
    assert r.returncode == 0 and " " not in r.stdout.replace('" ', "").split('"name"')[0]
    r2 = gslc("fmt", "-", stdin=r.stdout)
    assert r2.stdout == EXAMPLE.read_text()


def test_fmt_refuses_broken_input_and_leaves_it_alone(tmp_path):
    p = broken_copy(tmp_path)
    before = p.read_bytes()
    r = gslc("fmt", p)
    assert r.returncode == 1 and "GSL105" in r.stderr
    assert p.read_bytes() == before
    assert not list(tmp_path.glob(".*.tmp"))


def test_version_and_help():
    r = gslc("--version")
    assert r.returncode == 0 and r.stdout.startswith("gslc ")
    assert gslc().returncode == 2


def test_diagnostics_reference_is_generated_from_the_registry():
    doc = (ROOT / "docs" / "diagnostics.md").read_text()
    assert doc == render_markdown(), "regenerate: python -m gslc.diagnostics > docs/diagnostics.md"
    for code in CODES:
        assert doc.count(f"`{code}`") == 1
