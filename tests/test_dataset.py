"""gslc dataset: build (shards, splits, rejects, resume, collisions, Ray), stats, export, on the
shared GarmentCode data and on synthetic trees made from it."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pa = pytest.importorskip("pyarrow")
import pyarrow.dataset as pads  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402

from conftest import ROOT, sampled_spec_paths  # noqa: E402
from gslc.cli import main  # noqa: E402
from gslc.codec.garmentcode import encode, garment_to_spec, spec_to_garment  # noqa: E402
from gslc.dataset import PROMPT, RowOptions, build, compute, split_of, topology_key  # noqa: E402
from gslc.dataset.tokens import TokenCounter  # noqa: E402
from gslc.document import compact_text, print_gsl  # noqa: E402
from gslc.parse import parse  # noqa: E402

pytestmark = pytest.mark.shared
FRACTIONS = (0.6, 0.2, 0.2)  # large held-out sets, so that topology twins land outside train


def rows_of(out: Path) -> list[dict]:
    return sorted(pads.dataset(str(out / "data"), format="parquet").to_table().to_pylist(), key=lambda r: r["id"])


def files_of(out: Path) -> dict[str, bytes]:
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


def copy_garments(folders: list[Path], dest: Path) -> None:
    for f in folders:
        (dest / f.name).mkdir(parents=True)
        for name in (f"{f.name}_specification.json", "design_params.yaml"):
            shutil.copyfile(f / name, dest / f.name / name)


@pytest.fixture(scope="module")
def shared_build(shared_dir, tmp_path_factory):
    """All 164 shared garments, nested as they are, topology split, 20 inputs a shard, 2 jobs."""
    out = tmp_path_factory.mktemp("ds") / "shared"
    s = build([str(shared_dir)], out, RowOptions(split="topology", fractions=FRACTIONS, seed=3),
              shard_size=20, jobs=2)
    return out, s


@pytest.fixture(scope="module")
def small_tree(shared_dir, tmp_path_factory):
    """20 sampled garments in two nested batches; batch2 repeats 4 names of batch1."""
    root = tmp_path_factory.mktemp("tree")
    folders = [p.parent for p in sampled_spec_paths()]
    copy_garments(folders[:16], root / "batch1" / "part")
    copy_garments(folders[:4], root / "batch2")
    return root


# --- the shared data: counts, exactness, statistics, topology split -------------------------------

def test_counts_on_the_shared_garments(shared_dir, shared_build):
    out, s = shared_build
    specs = sorted(shared_dir.rglob("*_specification.json"))
    assert len(specs) == 164
    assert (s.inputs, s.rows, s.rejects) == (164, 164, 0) and s.inputs == s.rows + s.rejects
    rows = rows_of(out)
    expected = {("sampled/" + p.parent.name) if p.parent.parent.name == "sampled"
                else "patterns/" + p.name.removesuffix("_specification.json") for p in specs}
    assert {r["id"] for r in rows} == expected
    assert sorted(p.name for p in (out / "data").iterdir()) == sorted(
        f"{split}-{k:05d}-of-00009.parquet" for k in range(9) for split in ("train", "validation", "test")
        if any(r["split"] == split for r in rows[k * 20:(k + 1) * 20]))
    info = json.loads((out / "dataset_info.json").read_text())
    assert info["inputs"] == 164 and info["rejects"] == 0
    assert pq.read_table(out / "rejects.parquet").num_rows == 0
    for r in rows:  # labels come from design_params.yaml (the patterns/ specs have none)
        if r["id"].startswith("sampled/"):
            assert r["upper"] or r["bottom"]
        assert r["source"].endswith("_specification.json") and Path(r["source"]).is_file()


def test_every_row_decodes_back_to_its_spec(shared_build):
    out, _ = shared_build
    worst = 0.0
    for r in rows_of(out):
        spec = json.loads(Path(r["source"]).read_text())
        assert r["gsl"] == print_gsl(encode(spec)[0])  # the codec's canonical text, nothing else
        back = spec_to_garment(json.loads(json.dumps(garment_to_spec(parse(r["gsl"]).garment))))[0]
        orig = spec_to_garment(spec)[0]
        assert [p.name for p in back.panels] == [p.name for p in orig.panels]
        assert {(s.a, s.b, s.right_wrong) for s in back.stitches} == {(s.a, s.b, s.right_wrong) for s in orig.stitches}
        for a, b in zip(orig.panels, back.panels):
            assert [e.kind for e in a.edges] == [e.kind for e in b.edges]
            worst = max(worst, float(np.abs(a.vertices - b.vertices).max()) * 10)
    assert 0 < worst <= 0.0201  # mm: the codec's documented bound (docs/GSL.md, tests/test_codec.py)


def test_stats_equal_an_independent_count_from_the_specs(shared_dir, shared_build, tmp_path, capsys):
    out, _ = shared_build
    panels = stitches = 0
    per_panel, per_garment, kinds = [], [], Counter()
    for p in sorted(shared_dir.rglob("*_specification.json")):
        pattern = json.loads(p.read_text())["pattern"]
        panels += len(pattern["panels"])
        stitches += len(pattern["stitches"])
        per_garment.append(len(pattern["stitches"]))
        for panel in pattern["panels"].values():
            per_panel.append(len(panel["edges"]))
            for e in panel["edges"]:
                c = e.get("curvature")
                kinds[{"quadratic": "quadratics", "cubic": "cubics", "circle": "arcs"}[c["type"]]
                      if isinstance(c, dict) else ("quadratics" if c else "lines")] += 1
    s, dists = compute(out)
    assert (s.garments, s.panels, s.stitches) == (164, panels, stitches)
    assert s.edges_per_panel_mean == pytest.approx(np.mean(per_panel)) and s.edges_per_panel_max == max(per_panel)
    assert s.stitches_per_garment_mean == pytest.approx(np.mean(per_garment))
    assert s.stitches_per_garment_max == max(per_garment)
    assert s.edge_types == pytest.approx({k: kinds[k] / sum(per_panel) for k in ("lines", "quadratics", "cubics", "arcs")})
    assert s.tokens == "lexical" and s.tokens_max == max(r["lexical_tokens"] for r in rows_of(out))
    png = tmp_path / "h.png"
    rc = main(["dataset", "stats", str(out), "--histograms", str(png), "--json"])
    assert rc == 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    printed = json.loads(capsys.readouterr().out)
    assert (printed["garments"], printed["panels"], printed["stitches"], printed["rejects"]) == (164, panels, stitches, 0)


def test_topology_split_shares_no_topology(shared_build):
    out, _ = shared_build
    rows = rows_of(out)
    splits_of = defaultdict(set)
    for r in rows:
        splits_of[r["topology"]].add(r["split"])
        assert r["split"] == split_of(r["topology"], FRACTIONS, 3)
    assert all(len(v) == 1 for v in splits_of.values())
    twins = Counter(r["topology"] for r in rows)
    assert any(n > 1 and splits_of[t] != {"train"} for t, n in twins.items())  # twins were held out together
    by_id = defaultdict(set)  # the random split of the same garments would have split twins
    for r in rows:
        by_id[r["topology"]].add(split_of(r["id"], FRACTIONS, 3))
    assert any(len(v) > 1 for v in by_id.values())


def test_the_parquet_loads_with_datasets(shared_build, tmp_path, monkeypatch):
    monkeypatch.setenv("HF_DATASETS_OFFLINE", "1")
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_DATASETS_CACHE", str(tmp_path / "cache"))
    datasets = pytest.importorskip("datasets")
    out, s = shared_build
    d = datasets.load_dataset("parquet", data_dir=str(out))
    assert {k: v.num_rows for k, v in d.items()} == {k: v for k, v in s.splits.items() if v}
    assert set(d["train"].column_names) >= {"id", "gsl", "panels", "stitches", "split", "topology", "tokens_canonical"}


# --- splits and topology: properties --------------------------------------------------------------

@settings(max_examples=25, deadline=None)
@given(st.floats(0.05, 0.9), st.floats(0.0, 1.0), st.integers(0, 2**40))
def test_random_split_is_deterministic_and_follows_the_fractions(train, rest, seed):
    val = (1 - train) * rest
    fractions = (train, val, 1 - train - val)
    ids = [f"batch/{k}" for k in range(3000)]
    first = [split_of(i, fractions, seed) for i in ids]
    assert first == [split_of(i, fractions, seed) for i in ids]
    shares = Counter(first)
    for name, f in zip(("train", "validation", "test"), fractions):
        assert abs(shares[name] / len(ids) - f) < 0.04
    assert [split_of(i, fractions, seed + 1) for i in ids] != first or min(fractions) < 0.05


@settings(max_examples=20, deadline=None)
@given(st.data())
def test_topology_key_ignores_panel_names_and_sees_stitches(sampled_specs, data):
    name, spec = data.draw(st.sampled_from(sampled_specs))
    pattern = spec["pattern"]
    names = sorted(pattern["panels"])
    new = dict(zip(names, data.draw(st.permutations([f"p{k}" for k in range(len(names))]))))
    renamed = {"pattern": {"panels": {new[n]: pattern["panels"][n] for n in names},
                           "stitches": [[dict(e, panel=new[e["panel"]]) for e in s[:2]] + s[2:]
                                        for s in pattern["stitches"]]},
               "properties": spec.get("properties", {})}
    key = topology_key(encode(spec)[0])
    assert topology_key(encode(renamed)[0]) == key
    k = data.draw(st.integers(0, len(pattern["stitches"]) - 1))
    fewer = {**spec, "pattern": {**pattern, "stitches": pattern["stitches"][:k] + pattern["stitches"][k + 1:]}}
    assert topology_key(encode(fewer)[0]) != key


# --- synthetic trees: collisions, rejects, tokens, export, resume, Ray -----------------------------

def test_same_name_in_two_folders_is_two_rows(small_tree, tmp_path):
    out = tmp_path / "out"
    s = build([str(small_tree)], out, shard_size=8)
    assert (s.inputs, s.rows) == (20, 20)
    ids = [r["id"] for r in rows_of(out)]
    name = sorted((small_tree / "batch2").iterdir())[0].name
    assert {f"batch1/part/{name}", f"batch2/{name}"} <= set(ids) and len(set(ids)) == 20
    # two sources holding the same relative path would be one id: refused before anything is written
    rc = main(["dataset", "build", str(small_tree / "batch2"), str(small_tree / "batch1" / "part"),
               "-o", str(tmp_path / "clash")])
    assert rc == 2 and not (tmp_path / "clash").exists()


@pytest.fixture(scope="module")
def bpe(shared_build, tmp_path_factory):
    """A Qwen-style tokenizer (NFC, Qwen2's split, byte-level BPE) trained here on shared rows."""
    from tokenizers import Regex, Tokenizer, decoders, models, normalizers, pre_tokenizers, trainers

    from gslc.dataset.tokens import QWEN2_PATTERN

    tk = Tokenizer(models.BPE())
    tk.normalizer = normalizers.NFC()
    tk.pre_tokenizer = pre_tokenizers.Sequence([pre_tokenizers.Split(Regex(QWEN2_PATTERN), behavior="isolated"),
                                                pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False)])
    tk.decoder = decoders.ByteLevel()
    trainer = trainers.BpeTrainer(vocab_size=400, show_progress=False, initial_alphabet=pre_tokenizers.ByteLevel.alphabet())
    tk.train_from_iterator([r["gsl"] for r in rows_of(shared_build[0])[::20]], trainer)
    path = tmp_path_factory.mktemp("bpe") / "tokenizer.json"
    tk.save(str(path))
    return tk, path


def _png(path: Path) -> None:
    import matplotlib.image

    path.parent.mkdir(parents=True, exist_ok=True)
    matplotlib.image.imsave(path, np.ones((4, 4, 3)))


@pytest.fixture(scope="module")
def bad_tree(shared_dir, tmp_path_factory):
    """Four good garments (two with renders, one with broken design params) and bad inputs."""
    root = tmp_path_factory.mktemp("bad")
    folders = [p.parent for p in sampled_spec_paths()[40:44]]
    copy_garments(folders, root / "good")
    for f in folders[:2]:
        for view in ("front", "back"):
            _png(root / "good" / f.name / f"{f.name}_render_{view}.png")
    _png(root / "good" / folders[2].name / f"{folders[2].name}_render_front.png")  # no back view
    (root / "good" / folders[3].name / "design_params.yaml").write_text("design: [unclosed\n")
    spec = json.loads((folders[0] / f"{folders[0].name}_specification.json").read_text())
    bad = root / "bad"
    for name, text in {"broken": '{"pattern": {"panels": ', "latin1": b"\xff\xfe{}"}.items():
        (bad / name).mkdir(parents=True)
        p = bad / name / f"{name}_specification.json"
        p.write_bytes(text if isinstance(text, bytes) else text.encode())
    orphan = json.loads(json.dumps(spec))
    orphan["pattern"]["panels"]["lonely"] = next(iter(spec["pattern"]["panels"].values()))
    loose = json.loads(json.dumps(spec))
    next(iter(loose["pattern"]["panels"].values()))["edges"][0]["endpoints"] = [0, 99]
    crossed = json.loads(json.dumps(spec))  # the waistband's outline crosses itself: GarmentCode's sampler rejects it
    v = crossed["pattern"]["panels"]["wb_front"]["vertices"]
    v[1], v[2] = v[2], v[1]
    for name, s in {"orphan": orphan, "loose": loose, "crossed": crossed}.items():
        (bad / name).mkdir()
        (bad / name / f"{name}_specification.json").write_text(json.dumps(s))
    (bad / "huge").mkdir()
    with open(bad / "huge" / "huge_specification.json", "wb") as f:  # sparse: 17 MiB of nothing, no disk
        f.truncate(17 * 2**20)
    if os.geteuid() != 0:  # root reads any file
        (bad / "locked").mkdir()
        (bad / "locked" / "locked_specification.json").write_text("{}")
        (bad / "locked" / "locked_specification.json").chmod(0)
    return root


def test_rejects_are_rows_with_codes(bad_tree, bpe, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["dataset", "build", str(bad_tree), "-o", str(out), "--tokenizer", str(bpe[1]), "-j", "1", "-q",
               "--passes", "all"])
    printed = capsys.readouterr().out
    assert rc == 0  # rejects are data: non-zero only with --strict
    rejects = {r["id"]: r for r in pq.read_table(out / "rejects.parquet").to_pylist()}
    expected = {"bad/broken": "GSL701", "bad/latin1": "GSL701", "bad/huge": "GSL009", "bad/orphan": "GSL502",
                "bad/loose": "GSL705", "bad/crossed": "GSL403"}
    if os.geteuid() != 0:
        expected["bad/locked"] = "GSL006"
    assert {i: r["codes"][0] for i, r in rejects.items()} == expected
    assert all(r["messages"] and len(r["messages"]) == len(r["codes"]) for r in rejects.values())
    rows = rows_of(out)
    assert len(rows) == 4 and len(rows) + len(rejects) == sum(1 for _ in bad_tree.rglob("*_specification.json"))
    assert f"{len(rows) + len(rejects)} input(s): 4 rows" in printed
    broken_labels = [r for r in rows if "GSL941" in r["warnings"]]
    assert len(broken_labels) == 1 and broken_labels[0]["upper"] is None is broken_labels[0]["bottom"]
    tk = bpe[0]
    for r in rows:  # token counts: the tokenizer's, canonical and compact
        assert r["tokens_canonical"] == len(tk.encode(r["gsl"]).ids)
        assert r["tokens_compact"] == len(tk.encode(compact_text(r["gsl"])).ids)
    assert TokenCounter(str(bpe[1])).fast  # (so these rows were counted without encode)
    s, _ = compute(out)
    assert s.tokens == "tokenizer" and s.tokens_max == max(r["tokens_canonical"] for r in rows)
    assert main(["dataset", "build", str(bad_tree), "-o", str(tmp_path / "strict"), "--strict", "-q"]) == 1
    strict = {r["id"] for r in pq.read_table(tmp_path / "strict" / "rejects.parquet").to_pylist()}
    assert strict == set(expected) - {"bad/crossed"}  # the default passes are the structural ones
    (tmp_path / "tok.json").write_text("not a tokenizer")
    assert main(["dataset", "build", str(bad_tree), "-o", str(tmp_path / "t"), "--tokenizer",
                 str(tmp_path / "tok.json")]) == 2
    assert "GSL944" in capsys.readouterr().err


@pytest.fixture(scope="module")
def good_build(bad_tree, tmp_path_factory):
    out = tmp_path_factory.mktemp("good") / "out"
    build([str(bad_tree / "good")], out)
    return out


@pytest.mark.parametrize("fmt", ["llamafactory", "swift", "trl"])
def test_export_writes_dialogues_with_existing_images_and_reports_the_rest(good_build, tmp_path, capsys, fmt):
    out, dest = good_build, tmp_path / "export"
    rows = {r["id"]: r for r in rows_of(out)}
    rc = main(["dataset", "export", str(out), "--format", fmt, "-o", str(dest)])
    err = capsys.readouterr().err
    assert rc == 0 and "GSL942" in err and "2 row(s) without both images" in err
    records = []
    for f in sorted(dest.glob("*.json*")):
        if f.name == "dataset_info.json":
            continue
        records += json.loads(f.read_text()) if f.suffix == ".json" else [json.loads(x) for x in f.read_text().splitlines()]
    assert len(records) == 2
    for rec in records:
        user, assistant = rec["messages"]
        assert (user["role"], assistant["role"]) == ("user", "assistant")
        assert len(rec["images"]) == 2 and all(not Path(p).is_absolute() and (dest / p).is_file() for p in rec["images"])
        if fmt == "trl":
            assert user["content"] == [{"type": "image"}, {"type": "image"}, {"type": "text", "text": PROMPT}]
            text = assistant["content"][0]["text"]
        else:
            assert user["content"] == "<image><image>" + PROMPT
            text = assistant["content"]
        gid = rec["images"][0].split("/", 1)[1].rsplit("/", 1)[0]
        assert text == rows[gid]["gsl"] and (dest / rec["images"][0]).read_bytes() == Path(rows[gid]["image_front"]).read_bytes()
    if fmt == "llamafactory":
        info = json.loads((dest / "dataset_info.json").read_text())
        for entry in info.values():
            assert entry["formatting"] == "sharegpt" and (dest / entry["file_name"]).is_file()
            assert entry["columns"] == {"messages": "messages", "images": "images"}
    assert main(["dataset", "export", str(out), "--format", fmt, "-o", str(dest), "--strict"]) == 1


def test_jsonl_export_has_every_row_and_column(good_build, tmp_path):
    assert main(["dataset", "export", str(good_build), "--format", "jsonl", "-o", str(tmp_path)]) == 0
    lines = [json.loads(x) for f in sorted(tmp_path.glob("*.jsonl")) for x in f.read_text().splitlines()]
    assert sorted(lines, key=lambda r: r["id"]) == rows_of(good_build)


def test_usage_errors_exit_2_before_any_work(good_build, tmp_path, capsys):
    for argv in (["stats", str(good_build), "--format", "trl"],  # a flag of another action
                 ["build", str(good_build), "-o", str(tmp_path / "a"), "--passes", "no_such_pass"],
                 ["build", str(good_build), "-o", str(tmp_path / "b"), "--fractions", "0.5,0.5,0.5"],
                 ["build", str(good_build), "-o", str(tmp_path / "c"), "--shard", "3/3"],
                 ["export", str(good_build), "--format", "trl", "-o", str(good_build)],  # into the dataset
                 ["stats", str(tmp_path)]):  # not a dataset (GSL943)
        assert main(["dataset", *argv]) == 2, argv
    assert "GSL943" in capsys.readouterr().err
    assert not any((tmp_path / x).exists() for x in "abc")


@pytest.fixture(scope="module")
def small_build(small_tree, tmp_path_factory):
    """The small tree built in this process, 2 inputs a shard (10 shards)."""
    out = tmp_path_factory.mktemp("small") / "out"
    build([str(small_tree)], out, shard_size=2, jobs=1)
    return out


def test_array_jobs_complete_the_same_dataset(small_tree, small_build, tmp_path):
    out = tmp_path / "out"
    first = build([str(small_tree)], out, shard_size=2, part=(1, 3), jobs=2)
    assert (first.shards, first.shards_left) == (3, 7) and not (out / "dataset_info.json").exists()
    build([str(small_tree)], out, shard_size=2, part=(0, 3), jobs=2)
    last = build([str(small_tree)], out, shard_size=2, part=(2, 3), jobs=2)
    assert last.complete and files_of(out) == files_of(small_build)
    again = build([str(small_tree)], out, shard_size=2, resume=True)  # nothing left to compute
    assert (again.computed, again.shards_done_before, again.rows) == (0, 10, 20)
    assert files_of(out) == files_of(small_build)


def test_resume_after_sigterm_gives_the_same_bytes(small_tree, small_build, tmp_path):
    reference, out = small_build, tmp_path / "out"
    cmd = [sys.executable, "-m", "gslc", "dataset", "build", str(small_tree), "-o", str(out), "--shard-size", "2", "-j", "1"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list((out / "manifest").glob("*.json"))) < 2 and proc.poll() is None:
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    assert proc.returncode == 143  # interrupted mid-build (not finished before the signal)
    partial = files_of(out)
    assert 2 <= sum(k.startswith("manifest/") for k in partial) < 10 and "dataset_info.json" not in partial
    assert not [k for k in partial if k.rsplit("/", 1)[-1].startswith(".")]  # no temporary files left
    done = subprocess.run(cmd + ["--resume"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "complete from an earlier run" in done.stdout
    assert files_of(out) == files_of(reference)


def test_ray_engine_gives_the_rows_of_the_local_engine(small_tree, small_build, tmp_path):
    ray = pytest.importorskip("ray", reason="ray is not installed (pip install 'gslc[dataset]')")
    remote = tmp_path / "ray"
    try:  # one local Ray instance for the whole test (it takes seconds to start)
        s = build([str(small_tree)], remote, shard_size=2, engine="ray", jobs=2)
    finally:
        ray.shutdown()
    assert (s.inputs, s.rows) == (20, 20)
    assert files_of(remote) == files_of(small_build)
