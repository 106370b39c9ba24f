"""The batch runner (gslc/batch.py) through the commands that use it: mirrored output trees,
collisions and output-over-input refused before anything is written, atomic write sets,
SIGTERM cleanup and resume, --jobs, and counts that add up."""
from __future__ import annotations

import faulthandler
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import EXAMPLES, sampled_spec_paths
from gslc import batch
from gslc.cli import main
from gslc.diagnostics import Severity, make
from gslc.fileio import write_set

GSLC = [sys.executable, "-m", "gslc"]
EXAMPLE = EXAMPLES / "rand_FPSMHLZATP.gsl.json"
OTHER = EXAMPLES / "rand_51JWFTSYE7.gsl.json"


def tree(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture
def same_names(tmp_path) -> Path:
    """Two different garments with one file name, in two subfolders (a/x and b/x)."""
    root = tmp_path / "in"
    for sub, src in (("a", EXAMPLE), ("b", OTHER)):
        (root / sub).mkdir(parents=True)
        shutil.copy(src, root / sub / "x.gsl.json")
    return root


@pytest.mark.parametrize("command, outputs", [
    ("decode", {"a/x_specification.json", "b/x_specification.json"}),
    ("repair", {"a/x.gsl.json", "b/x.gsl.json"}),
    ("lower", {"a/x.obj", "a/x.boxmesh.npz", "b/x.obj", "b/x.boxmesh.npz"}),
])
def test_same_names_in_subfolders_are_two_garments(same_names, tmp_path, capsys, command, outputs):
    out = tmp_path / "out"
    assert main([command, str(same_names), "-o", str(out), "-q"]) == 0
    written = tree(out)
    assert set(written) == outputs
    first = sorted(outputs)[0]
    assert written[first] != written[first.replace("a/", "b/")]  # two garments, not one written twice
    assert "2 input(s): 2 written, 0 failed" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["decode", "repair", "lower", "render"])
def test_two_inputs_mapping_to_one_output_are_refused_before_writing(same_names, tmp_path, capsys, command):
    out = tmp_path / "out"
    rc = main([command, str(same_names / "a" / "x.gsl.json"), str(same_names / "b" / "x.gsl.json"), "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "error[GSL901]" in err and "Traceback" not in err
    assert not out.exists()


def test_encode_mirrors_the_garmentcode_tree_and_refuses_collisions(shared_dir, tmp_path, capsys):
    specs = sampled_spec_paths()[:2]
    root = tmp_path / "in"
    for sub, spec in zip("ab", specs):
        (root / sub).mkdir(parents=True)
        shutil.copy(spec, root / sub / "x_specification.json")
    assert main(["encode", str(root), "-o", str(tmp_path / "out"), "-q"]) == 0
    assert set(tree(tmp_path / "out")) == {"a/x.gsl.json", "b/x.gsl.json"}
    assert main(["encode", str(root / "a" / "x_specification.json"), str(root / "b" / "x_specification.json"),
                 "-o", str(tmp_path / "flat")]) == 2
    assert "GSL901" in capsys.readouterr().err and not (tmp_path / "flat").exists()


@pytest.mark.parametrize("command", ["repair", "decode", "lower"])
def test_output_folder_equal_to_the_input_folder_needs_force(same_names, capsys, command):
    before = tree(same_names)
    assert main([command, str(same_names), "-o", str(same_names)]) == 2
    assert "error[GSL902]" in capsys.readouterr().err
    assert tree(same_names) == before
    if command == "repair":  # canonical inputs: with --force the rewrite leaves them byte-identical
        assert main([command, str(same_names), "-o", str(same_names), "--force", "-q"]) == 0
        assert tree(same_names) == before


@pytest.mark.parametrize("command", ["encode", "decode", "repair", "lower"])
def test_an_existing_file_as_output_of_several_inputs_is_a_usage_error(same_names, tmp_path, capsys, command):
    target = tmp_path / "taken.json"
    target.write_text("keep me")
    inputs = [str(same_names)] if command != "encode" else [str(EXAMPLES)]
    rc = main([command, *inputs, "-o", str(target)])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    assert ("GSL903" in err) or command == "encode"  # encode finds no *_specification.json in examples/: GSL006
    assert target.read_text() == "keep me"


def test_counts_add_up_and_a_bad_file_does_not_stop_the_batch(same_names, tmp_path, capsys):
    (same_names / "a" / "broken.gsl.json").write_text('{"meta": {"version": "1.0"')
    out = tmp_path / "out"
    assert main(["repair", str(same_names), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "3 input(s): 2 written, 1 failed" in err and "broken.gsl.json: GSL002" in err
    assert set(tree(out)) == {"a/x.gsl.json", "b/x.gsl.json"}


def test_jobs_give_the_same_bytes(shared_dir, tmp_path):
    src = tmp_path / "specs"
    for p in sampled_spec_paths()[:24]:
        (src / p.parent.name).mkdir(parents=True)
        shutil.copy(p, src / p.parent.name / p.name)
    one, two = tmp_path / "j1", tmp_path / "j2"
    assert main(["encode", str(src), "-o", str(one), "-j", "1", "-q"]) == 0
    assert main(["encode", str(src), "-o", str(two), "-j", "2", "-q"]) == 0
    assert tree(one) == tree(two) and len(tree(one)) == 24


def test_a_failing_item_function_is_one_coded_failure(tmp_path):
    """A bug in a per-item function (here: one that raises on one input) fails that item with
    GSL905 and the run goes on, in-process and in the pool alike."""
    items = [batch.Item(tmp_path / f"{k}.txt", Path(f"{k}.txt")) for k in range(4)]
    tasks = batch.plan(items, str(tmp_path / "out"), lambda rel: (rel,))

    def upper(task):
        if task.item.src.name == "2.txt":
            raise ZeroDivisionError("division by zero")
        return batch.Outcome(True, {task.targets[0]: task.item.src.name.upper().encode()})

    for jobs in (1, 2):
        summary = batch.run(tasks, upper, jobs=jobs)
        assert (summary.inputs, summary.written, summary.failed) == (4, 3, 1)
        assert summary.failures[0][1].startswith("GSL905: internal error: ZeroDivisionError")
        assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["0.txt", "1.txt", "3.txt"]


@pytest.mark.parametrize("death", ["segfault", "exit"])
def test_a_worker_that_dies_fails_its_item_alone(tmp_path, death):
    """A worker process killed on one item (a native crash, the OOM killer) fails that item with
    GSL905 and the batch goes on in a new worker; multiprocessing.Pool hung on it for ever."""
    items = [batch.Item(tmp_path / f"{k}.txt", Path(f"{k}.txt")) for k in range(6)]
    tasks = batch.plan(items, str(tmp_path / "out"), lambda rel: (rel,))

    def upper(task):
        if task.item.src.name == "3.txt":
            if death == "segfault":
                faulthandler.disable()  # pytest's traceback dump of the crash would only be noise
                os.kill(os.getpid(), signal.SIGSEGV)
            os._exit(3)
        return batch.Outcome(True, {task.targets[0]: task.item.src.name.upper().encode()})

    summary = batch.run(tasks, upper, jobs=2)
    assert (summary.inputs, summary.written, summary.failed) == (6, 5, 1)
    path, first = summary.failures[0]
    assert path.name == "3.txt" and first.startswith("GSL905: internal error: the worker process died")
    assert ("SIGSEGV" if death == "segfault" else "exit status 3") in first
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["0.txt", "1.txt", "2.txt", "4.txt", "5.txt"]


def test_a_write_set_that_fails_leaves_none_of_its_files(tmp_path):
    first, blocked = tmp_path / "set" / "a.obj", tmp_path / "set" / "b.npz"
    blocked.mkdir(parents=True)  # a folder where the set's last file belongs: its rename fails
    with pytest.raises(OSError):
        write_set({first: b"mesh", blocked: b"sidecar"}, [first, blocked])
    assert not first.exists() and [p.name for p in (tmp_path / "set").iterdir()] == ["b.npz"]


def _wait_for(predicate, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_sigterm_mid_batch_leaves_complete_sets_and_a_rerun_finishes(shared_dir, tmp_path, jobs):
    """Kill `gslc lower` with SIGTERM while it writes: no temporary file, no half set (mesh
    without sidecar), exit 143; `--skip-existing` then completes the rest, and the result is
    byte-identical to an uninterrupted run."""
    specs = tmp_path / "specs"
    for p in sampled_spec_paths()[:20]:
        (specs / p.parent.name).mkdir(parents=True)
        shutil.copy(p, specs / p.parent.name / p.name)
    src = tmp_path / "gsl"
    assert main(["encode", str(specs), "-o", str(src), "-q"]) == 0
    garments = sorted(src.rglob("*.gsl.json"))
    out = tmp_path / "out"
    cmd = GSLC + ["lower", str(src), "-o", str(out), "--format", "obj,ply", "--resolution", "2", "-j", jobs]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    assert _wait_for(lambda: len(list(out.rglob("*.npz"))) >= 3, 120), "the batch never got going"
    proc.send_signal(signal.SIGTERM)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 143 and "Traceback" not in err, err
    files = [p for p in out.rglob("*") if p.is_file()]
    assert not [p for p in files if p.name.endswith(".tmp")]
    stems = {p.parent / p.name.split(".")[0] for p in files}
    done = [s for s in stems if s.with_name(s.name + ".boxmesh.npz").exists()]
    assert 3 <= len(done) < len(garments)
    for s in stems:  # every set complete: obj, ply and sidecar together, or nothing
        assert all(s.with_name(s.name + x).exists() for x in (".obj", ".ply", ".boxmesh.npz")), s

    r = subprocess.run(cmd + ["--skip-existing"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert f"{len(garments)} input(s): {len(garments) - len(done)} written, 0 failed, {len(done)} skipped" in r.stderr
    fresh = tmp_path / "fresh"
    assert main(["lower", str(src), "-o", str(fresh), "--format", "obj,ply", "--resolution", "2", "-q"]) == 0
    assert tree(out) == tree(fresh)


def test_sigterm_removes_the_stale_summary_of_an_earlier_sim(tmp_path):
    pytest.importorskip("warp")
    src = tmp_path / "in"
    src.mkdir()
    for g in (EXAMPLE, OTHER):
        shutil.copy(g, src / g.name)
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text(json.dumps({"garments": 2, "success": 2, "stale": True}))
    proc = subprocess.Popen(GSLC + ["sim", str(src), "-o", str(out), "--resolution", "6", "--frames", "400"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    assert _wait_for(lambda: not (out / "summary.json").exists(), 60)
    proc.send_signal(signal.SIGTERM)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 143 and "Traceback" not in err, err
    assert not (out / "summary.json").exists()
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


def test_discover_names_every_missing_input(tmp_path):
    with pytest.raises(batch.BatchError) as e:
        batch.discover([str(tmp_path / "nope"), str(tmp_path)], ("*.gsl.json",))
    codes = [(d.code, Path(d.file).name) for d in e.value.diagnostics]
    assert codes == [("GSL006", "nope"), ("GSL006", tmp_path.name)]
    assert all(d.severity is Severity.ERROR for d in e.value.diagnostics)
    assert make("GSL905", "x").severity is Severity.ERROR


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full (Linux)")
@pytest.mark.parametrize("command", [["decode", str(EXAMPLE)], ["repair", str(EXAMPLE)],
                                     ["fmt", "-", "<", str(EXAMPLE)], ["lint", "--format", "json", str(EXAMPLE)]])
def test_a_full_disk_on_stdout_is_a_coded_error(command):
    r = subprocess.run(" ".join(GSLC + command) + " > /dev/full", shell=True, capture_output=True, text=True)
    assert r.returncode == 2 and "error[GSL904]" in r.stderr and "Traceback" not in r.stderr, r.stderr


@pytest.mark.parametrize("command", [["fmt"], ["lint"], ["repair"]])
def test_unbounded_standard_input_ends_with_a_coded_error(command):
    """/dev/zero on stdin: read no further than the document limit, then GSL009 (exit 1)."""
    r = subprocess.run(" ".join(GSLC + command + ["-"]) + " < /dev/zero", shell=True, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 1 and "GSL009" in r.stderr + r.stdout and "Traceback" not in r.stderr


def test_a_spec_nested_too_deeply_fails_alone(tmp_path, capsys):
    src = tmp_path / "in"
    src.mkdir()
    (src / "deep_specification.json").write_text("[" * 100_000 + "]" * 100_000)
    (src / "broken_specification.json").write_text('{"pattern": ')
    rc = main(["encode", str(src), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 1 and "2 input(s): 0 written, 2 failed" in err and "GSL905" not in err and "Traceback" not in err
    assert main(["roundtrip", str(src)]) == 1 and "GSL701" in capsys.readouterr().err


def test_discover_keeps_one_item_per_real_file(tmp_path, monkeypatch):
    # a spec, a link to it in another folder, a link to its folder, a link to a link; given
    # through the folder, a relative path with "..", the link to the folder and the file itself
    real = tmp_path / "real"
    (real / "a").mkdir(parents=True)
    (real / "b").mkdir()
    (real / "a" / "x.gsl.json").write_text("{}")
    (real / "a" / "y.gsl.json").write_text("{}")
    (real / "b" / "x.gsl.json").symlink_to(real / "a" / "x.gsl.json")
    (real / "b" / "z.gsl.json").symlink_to(Path("x.gsl.json"))  # (relative, to the link beside it)
    (real / "c").symlink_to(real / "a", target_is_directory=True)
    (tmp_path / "alias").symlink_to(real, target_is_directory=True)
    monkeypatch.chdir(real / "b")
    inputs = [str(real), "../a", str(tmp_path / "alias"), str(real / "a" / "y.gsl.json")]
    items = batch.discover(inputs, ("*.gsl.json",))
    assert [(it.src, it.rel.as_posix()) for it in items] == [(real / "a" / "x.gsl.json", "a/x.gsl.json"),
                                                             (real / "a" / "y.gsl.json", "a/y.gsl.json")]
    # the realpath of every path below an input, links followed where they are, as os.path's
    for top in (real, Path(".."), tmp_path / "alias"):
        folders = {top: os.path.realpath(top)}
        below = [top / rel for rel in ("a/x.gsl.json", "b/x.gsl.json", "b/z.gsl.json", "c/y.gsl.json", "c", "b/nope")]
        assert [batch._realpath_below(p, folders) for p in below] == [os.path.realpath(p) for p in below]
