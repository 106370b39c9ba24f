"""`gslc dataset build`: GarmentCode folders → sharded Parquet, rejects, a dataset card.

The inputs (every `*_specification.json` below the sources, sorted by garment id) are cut into
shards of `shard_size` inputs; shard k writes `data/{split}-{k:05d}-of-{N:05d}.parquet` per split
it has rows for (the layout `datasets.load_dataset("parquet", data_dir=OUT)` reads as splits),
then `manifest/shard-{k:05d}-of-{N:05d}.json` last, atomically: its rows per split, its rejects
with their codes and messages, the SHA-256 of its files and the options that made them. A shard
is done when its manifest exists and agrees with the files and the options, which is what
`resume` checks. When every shard is done (in one run, or across `--shard I/N` array jobs), the
run that finds them so writes `rejects.parquet`, `dataset_info.json` and the card `README.md`.

Rows are computed by `garment.build_row` — in this process, in gslc/batch.py's process pool, or as
Ray tasks — and written by this process only, one shard at a time (memory: the rows of the shards
in flight). Parquet bytes are deterministic: rows sorted by id, a fixed schema, zstd, no
timestamps, so a resumed build writes the same bytes as an uninterrupted one.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import time
from collections import Counter
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Callable, Iterator, Sequence

from .. import __version__, batch
from ..diagnostics import Diagnostic, Severity, make
from ..fileio import write_set
from .garment import SPEC_SUFFIX, SPLITS, RowOptions, build_row, garment_id

DATA_DIR, MANIFEST_DIR = "data", "manifest"
REJECTS, INFO, CARD = "rejects.parquet", "dataset_info.json", "README.md"
DEFAULT_SHARD_SIZE = 5000


def schema():
    import pyarrow as pa

    s, i = pa.string(), pa.int32()
    return pa.schema([
        ("id", s), ("source", s), ("gsl", s), ("content_hash", s),
        ("panels", i), ("edges", i), ("stitches", i), ("edges_per_panel", pa.list_(i)),
        ("lines", i), ("quadratics", i), ("cubics", i), ("arcs", i),
        ("upper", s), ("wb", s), ("bottom", s), ("topology", s), ("split", s),
        ("lexical_tokens", i), ("tokens_canonical", i), ("tokens_compact", i),
        ("image_front", s), ("image_back", s), ("sim_mesh", s), ("body_measurements", s),
        ("warnings", pa.list_(s)),
    ])


def rejects_schema():
    import pyarrow as pa

    return pa.schema([("id", pa.string()), ("source", pa.string()),
                      ("codes", pa.list_(pa.string())), ("messages", pa.list_(pa.string()))])


@dataclass
class BuildSummary:
    inputs: int = 0
    rows: int = 0
    rejects: int = 0
    shards: int = 0
    shards_done_before: int = 0  # complete from an earlier run (resume)
    shards_left: int = 0  # other array jobs' shards still missing (--shard I/N)
    splits: dict[str, int] = field(default_factory=dict)
    reject_codes: dict[str, int] = field(default_factory=dict)  # first error code → rejects
    seconds: float = 0.0
    computed: int = 0  # inputs this run computed (not resumed)

    @property
    def complete(self) -> bool:
        return self.shards_left == 0

    def to_dict(self) -> dict:
        return dict(inputs=self.inputs, rows=self.rows, rejects=self.rejects, shards=self.shards,
                    shards_done_before=self.shards_done_before, shards_left=self.shards_left,
                    splits=self.splits, reject_codes=self.reject_codes, seconds=round(self.seconds, 3),
                    computed=self.computed)


def discover(sources: Sequence[str]) -> list[batch.Task]:
    """One task per spec below the sources, sorted by garment id; GSL006 for a source without
    specs, GSL901 for two specs with one id (two sources holding the same relative path)."""
    items = batch.discover(sources, ["*" + SPEC_SUFFIX])
    by_id: dict[str, batch.Item] = {}
    problems = []
    for it in items:
        gid = garment_id(it.rel)
        if gid in by_id:
            problems.append(_problem("GSL901", f"{by_id[gid].src} and {it.src} are both garment {gid!r}", it.src,
                                        help="build them into different outputs, or give their parent folder "
                                             "as the source so their ids differ"))
        by_id[gid] = it
    if problems:
        raise batch.BatchError(problems)
    return [batch.Task(by_id[k], ()) for k in sorted(by_id)]


def _problem(code: str, message: str, path: Path, help: str | None = None) -> Diagnostic:
    return replace(make(code, message, help=help), file=str(path))


def shard_name(k: int, n: int) -> str:
    return f"{k:05d}-of-{n:05d}"


def _parquet(rows: list[dict], sch) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    sink = io.BytesIO()
    pq.write_table(pa.Table.from_pylist(rows, schema=sch), sink, compression="zstd", compression_level=3,
                   row_group_size=1024)
    return sink.getvalue()


def _reject(task: batch.Task, diags: Sequence[Diagnostic]) -> dict:
    errors = [d for d in diags if d.severity is Severity.ERROR] or list(diags)
    return dict(id=garment_id(task.item.rel), source=os.path.realpath(task.item.src),
                codes=[d.code for d in errors], messages=[d.message for d in errors])


def _shard_files(out: Path, k: int, n: int, tasks: Sequence[batch.Task],
                 outcomes: list[tuple[batch.Task, batch.Outcome]], options: dict) -> tuple[dict[Path, bytes], list[Path]]:
    """A shard's files (Parquet per split with rows, the manifest last) and their write order;
    the same whatever order the outcomes came back in."""
    by_split: dict[str, list[dict]] = {s: [] for s in SPLITS}
    rejects = []
    for task, o in outcomes:
        if o.ok:
            by_split[o.result["split"]].append(o.result)
        else:
            rejects.append(_reject(task, o.diagnostics))
    files: dict[Path, bytes] = {}
    sch = schema()
    for split, rows in by_split.items():
        if rows:
            rows.sort(key=lambda r: r["id"])
            files[out / DATA_DIR / f"{split}-{shard_name(k, n)}.parquet"] = _parquet(rows, sch)
    manifest = dict(shard=k, of=n, gslc=__version__, options=options,
                    inputs=_ids_digest(tasks),
                    rows={s: len(r) for s, r in by_split.items()},
                    rejects=sorted(rejects, key=lambda r: r["id"]),
                    files={p.relative_to(out).as_posix(): hashlib.sha256(b).hexdigest() for p, b in files.items()})
    mpath = out / MANIFEST_DIR / f"shard-{shard_name(k, n)}.json"
    files[mpath] = (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode()
    return files, list(files)


def _ids_digest(tasks) -> str:
    h = hashlib.sha256()
    for t in tasks:
        h.update(garment_id(t.item.rel).encode() + b"\0")
    return h.hexdigest()


def read_manifest(out: Path, k: int, n: int, tasks: Sequence[batch.Task] | None, options: dict | None) -> dict | None:
    """Shard k's manifest when it is complete and (given tasks and options) was made from these
    inputs with these options and its files are the ones it lists; else None."""
    path = out / MANIFEST_DIR / f"shard-{shard_name(k, n)}.json"
    try:
        m = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if options is not None and m.get("options") != options:
        return None
    if tasks is not None and m.get("inputs") != _ids_digest(tasks):
        return None
    for rel, digest in m.get("files", {}).items():
        try:
            if hashlib.sha256((out / rel).read_bytes()).hexdigest() != digest:
                return None
        except OSError:
            return None
    return m


def _stale(out: Path, keep: set[str], mine: set[str]) -> list[Path]:
    """Files of earlier builds in OUT that this one must not leave beside its own: shard files
    of another shard count, and (without resume) this run's own shards, plus the whole-build files."""
    found = []
    for sub in (DATA_DIR, MANIFEST_DIR):
        d = out / sub
        if d.is_dir():
            for f in d.iterdir():
                tag = f.name.rsplit(".", 1)[0][-14:]  # "00003-of-00008"
                if f.suffix in (".parquet", ".json") and (tag in mine or tag not in keep):
                    found.append(f)
                elif f.name.startswith(".") and f.suffix == ".tmp":  # a killed (SIGKILL) run's temporary file
                    found.append(f)
    return found + [out / REJECTS, out / INFO, out / CARD]


def build(sources: Sequence[str], out: str | Path, options: RowOptions = RowOptions(), *,
          shard_size: int = DEFAULT_SHARD_SIZE, part: tuple[int, int] = (0, 1), jobs: int = 1,
          resume: bool = False, engine: str = "local", ray_address: str | None = None,
          progress: bool = False, force: bool = False,
          on_item: Callable[[batch.Task, batch.Outcome, Callable[[str], None]], None] | None = None) -> BuildSummary:
    """Build the dataset of `sources` into `out` (see the module's docstring); `part` = (I, N)
    builds only the shards k with k mod N = I. Raises batch.BatchError on usage or I/O problems."""
    t0 = time.perf_counter()
    out = Path(out)
    tasks = discover(sources)
    if out.exists() and not out.is_dir():
        raise batch.BatchError([_problem("GSL903", f"-o {out} is a file; a dataset is a folder", out)])
    if not force:
        batch.plan([], str(out), lambda rel: (), input_dirs=sources)  # -o an input folder: GSL902
    fingerprint = options.fingerprint()
    n = max(1, -(-len(tasks) // shard_size))
    shards = [tasks[k * shard_size:(k + 1) * shard_size] for k in range(n)]
    mine = [k for k in range(n) if k % part[1] == part[0]]
    summary = BuildSummary(inputs=sum(len(shards[k]) for k in mine), shards=len(mine))
    done = {k: m for k in mine if resume and (m := read_manifest(out, k, n, shards[k], fingerprint)) is not None}
    todo_shards = [k for k in mine if k not in done]
    batch.remove_stale(_stale(out, {shard_name(k, n) for k in range(n)},
                              {shard_name(k, n) for k in todo_shards}))
    for m in done.values():
        _add(summary, m)
    summary.shards_done_before = len(done)
    todo = [(k, t) for k in todo_shards for t in shards[k]]
    summary.computed = len(todo)
    fn = partial(build_row, options)
    if options.tokenizer is not None:
        from .garment import token_counter

        token_counter(options.tokenizer)  # loaded before a pool forks: workers share it
    bar = batch.Progress(len(todo), "dataset", progress, unit=" garments", failures="rejects")
    pending: dict[int, list[tuple[batch.Task, batch.Outcome]]] = {k: [] for k in todo_shards}
    rejected = 0
    try:
        with batch.interruptible():
            run = _ray_outcomes(ray_address, jobs) if engine == "ray" else partial(batch.outcomes, jobs=jobs)
            for i, o, _ in run([t for _, t in todo], fn):  # rows carry no files: no write errors
                k, task = todo[i]
                if on_item is not None:
                    on_item(task, o, bar.write)
                rejected += not o.ok
                pending[k].append((task, o))
                bar.step(rejected)
                if len(pending[k]) == len(shards[k]):
                    files, order = _shard_files(out, k, n, shards[k], pending.pop(k), fingerprint)
                    try:
                        write_set(files, order)
                    except OSError as e:
                        raise batch.BatchError([_problem("GSL904", f"cannot write {e.filename or out}: "
                                                                      f"{e.strerror or e}", out)]) from None
                    _add(summary, json.loads(files[order[-1]]))
    finally:
        bar.close()
    everything = [read_manifest(out, k, n, None, None) for k in range(n)]
    summary.shards_left = sum(m is None for m in everything)
    if summary.complete:
        _finish(out, everything, fingerprint, n)
    summary.seconds = time.perf_counter() - t0
    return summary


def _add(summary: BuildSummary, manifest: dict) -> None:
    for s, c in manifest["rows"].items():
        summary.splits[s] = summary.splits.get(s, 0) + c
        summary.rows += c
    for r in manifest["rejects"]:
        summary.rejects += 1
        code = r["codes"][0] if r["codes"] else "?"
        summary.reject_codes[code] = summary.reject_codes.get(code, 0) + 1


def _ray_outcomes(address: str | None, jobs: int):
    """An `outcomes`-like engine: the same per-item function as Ray tasks, a few items per task
    (a Ray task costs ~1 ms; a garment ~2), results as they finish."""
    import ray

    if not ray.is_initialized():
        try:
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(num_cpus=jobs, include_dashboard=False, log_to_driver=False)
        except Exception as e:  # ray raises ConnectionError, RuntimeError, ValueError... for a cluster it cannot use
            raise batch.BatchError([_problem("GSL947", f"cannot {'join the Ray cluster at ' + address if address else 'start Ray'}: "
                                                       f"{str(e).splitlines()[0] if str(e) else type(e).__name__}",
                                             Path(address or "ray"),
                                             help="check --ray-address (`ray status` on the cluster), or use --engine local")]) from None

    @ray.remote
    def rows(fn, chunk):
        # the runner's own guard: an exception in fn is one GSL905 item, as in the process pool
        return [(k, batch._guarded(fn, t), None) for k, t in chunk]

    def run(tasks: list[batch.Task], fn) -> Iterator[tuple[int, batch.Outcome, None]]:
        indexed = list(enumerate(tasks))
        size = max(1, min(64, len(indexed) // (4 * jobs) or 1))
        fn_ref = ray.put(fn)
        waiting = [rows.remote(fn_ref, indexed[i:i + size]) for i in range(0, len(indexed), size)]
        try:
            while waiting:
                ready, waiting = ray.wait(waiting, num_returns=1)
                yield from ray.get(ready[0])
        finally:
            for ref in waiting:
                ray.cancel(ref, force=True)
    return run


def _finish(out: Path, manifests: list[dict], options: dict, n: int) -> None:
    """The whole-build files, from the manifests alone: rejects.parquet, dataset_info.json, README.md."""
    rejects = sorted((r for m in manifests for r in m["rejects"]), key=lambda r: r["id"])
    splits = {s: sum(m["rows"][s] for m in manifests) for s in SPLITS}
    codes = Counter(r["codes"][0] if r["codes"] else "?" for r in rejects)
    info = dict(
        builder=f"gslc dataset build (gslc {__version__})", options=options, shards=n,
        inputs=sum(splits.values()) + len(rejects), rows=sum(splits.values()), rejects=len(rejects),
        reject_codes=dict(sorted(codes.items())),
        splits={s: dict(num_examples=c, files=sorted(f for m in manifests for f in m["files"]
                                                    if f.startswith(f"{DATA_DIR}/{s}-")))
                for s, c in splits.items()},
        features={f.name: str(f.type) for f in schema()},
    )
    files = {out / REJECTS: _parquet(rejects, rejects_schema()),
             out / INFO: (json.dumps(info, indent=1, sort_keys=True) + "\n").encode(),
             out / CARD: card(info).encode()}
    write_set(files, [out / REJECTS, out / INFO, out / CARD])


def card(info: dict) -> str:
    """The dataset card (README.md): Hugging Face's YAML header naming the splits' files, then
    what the rows are and how they were made."""
    head = ["---", "configs:", "- config_name: default", "  data_files:"]
    for s, v in info["splits"].items():
        if v["num_examples"]:
            head += [f"  - split: {s}", f"    path: {DATA_DIR}/{s}-*.parquet"]
    head += ["---", ""]
    o = info["options"]
    body = f"""# GarmentCode garments as PatternGSL

Built by {info['builder']} from GarmentCode specifications: one row per garment with its canonical
GSL text, counts, garment type labels (`design_params.yaml`'s `design.meta`), panel-graph topology
key, split, token counts and the paths of the dataset's own renders, draped mesh and body
measurements where the garment folder has them.

| | |
|---|---|
| inputs | {info['inputs']} |
| rows | {info['rows']} ({', '.join(f"{s} {v['num_examples']}" for s, v in info['splits'].items())}) |
| rejects | {info['rejects']} (`{REJECTS}`: id, source, codes, messages) |
| shards | {info['shards']} |
| analysis passes | {o['passes'] if o['passes'] == 'all' else ', '.join(o['passes'])} |
| split | {o['split']}, fractions {o['fractions']}, seed {o['seed']} |
| tokenizer | {'sha256 ' + o['tokenizer_sha256'] if o['tokenizer_sha256'] else 'none (lexical token counts only)'} |

Splits: `random` cuts SHA-256(seed:id) at the cumulative fractions; `topology` cuts
SHA-256(seed:topology), so every garment of one panel-graph topology is in one split. The topology
key is the Weisfeiler-Lehman hash of the panel graph (a node per panel labelled with its edge count,
an edge per stitch), the same for garments equal up to renaming their panels (docs/dataset.md).

Images: `image_front` / `image_back` are the garment folder's own `*_render_front.png` /
`*_render_back.png`, or empty; `gslc dataset export` reports rows without both.

Load: `datasets.load_dataset("parquet", data_dir=THIS_FOLDER)`, or `pyarrow.dataset.dataset(THIS_FOLDER + "/data")`.
"""
    return "\n".join(head) + body
