"""The one batch runner that every batch command uses (and the dataset builder's local engine).

A command hands it three things: the input patterns, a function naming an item's outputs from its
relative path, and a per-item function `Task -> Outcome`. The runner does the rest, once for all:

- discovery: files named directly, `*.gsl.json`-style matches under folders (recursively);
  an item's relative path is kept, so the output tree mirrors the input tree under `-o`;
- the path map, checked before anything is written: two inputs mapping to one output (GSL901),
  an output that would replace an input or `-o` equal to an input folder (GSL902, unless `force`),
  `-o` an existing file with several inputs (GSL903);
- execution: in-process for one job, else a fork-based process pool (`jobs`); each item's files
  are written where they were computed (meshes do not travel back through pipes), and a worker
  stopped mid-write removes what it left;
- writes: each item's outputs as one set, every file atomic (temporary file + rename), the set's
  last file last: an item is done when its last output exists, which is what `skip_existing`
  (resume) checks. SIGTERM is handled like SIGINT: temporary files and a half-renamed set are
  removed, and the run ends with exit status 143 (130 for SIGINT);
- progress on a terminal (tqdm; off when stderr is not a TTY or when quiet) and a summary whose
  counts always add up: inputs = written + failed + skipped.

Commands differ only in the per-item function and how they print its outcome.
"""
from __future__ import annotations

import collections
import contextlib
import os
import signal
import sys
import threading
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Sequence

from .diagnostics import Diagnostic, Severity, make
from .fileio import remove_pending, write_set


@dataclass(frozen=True)
class Item:
    src: Path  # the input file
    rel: Path  # its path below the folder it was found in (its name when given directly)


@dataclass(frozen=True)
class Task:
    item: Item
    targets: tuple[Path, ...]  # where its outputs may go (empty for commands that write nothing)


@dataclass
class Outcome:
    """What a per-item function returns (it must pickle: it comes back from a worker)."""
    ok: bool
    files: dict[Path, bytes] = field(default_factory=dict)  # keys among the task's targets
    diagnostics: list[Diagnostic] = field(default_factory=list)
    sources: dict[str, str] = field(default_factory=dict)  # file → text, for code frames in diagnostics
    stats: dict[str, Any] = field(default_factory=dict)  # numbers the command sums or shows
    stdout: str | None = None  # text for standard output (one-input commands without -o)
    result: Any = None  # anything else the command collects from the item (e.g. its scores)


@dataclass
class Summary:
    inputs: int = 0
    written: int = 0  # items whose outputs were written (or, for commands that write nothing, that passed)
    failed: int = 0
    skipped: int = 0  # complete from an earlier run (skip_existing)
    totals: dict[str, float] = field(default_factory=dict)  # numeric stats summed over successful items
    failures: list[tuple[Path, str]] = field(default_factory=list)  # (input, first error) per failed item

    def count(self, out: Outcome) -> None:
        """A written item: its numeric stats join the totals."""
        self.written += 1
        for key, v in out.stats.items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                self.totals[key] = self.totals.get(key, 0) + v

    def fail(self, src: Path, diagnostics: Sequence[Diagnostic]) -> None:
        self.failed += 1
        first = next((d for d in diagnostics if d.severity is Severity.ERROR), None)
        self.failures.append((src, f"{first.code}: {first.message}" if first else "failed"))

    def to_dict(self) -> dict:
        return dict(inputs=self.inputs, written=self.written, failed=self.failed, skipped=self.skipped,
                    totals=self.totals, failures=[dict(input=str(p), error=e) for p, e in self.failures])


class BatchError(Exception):
    """A usage or I/O problem found before (or while) writing: the run writes nothing more."""

    def __init__(self, diagnostics: list[Diagnostic]):
        super().__init__("; ".join(d.message for d in diagnostics))
        self.diagnostics = diagnostics


class Interrupted(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so every `finally` and atomic-write cleanup runs."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.exit_status = 128 + signum


def default_jobs() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


# --- discovery and the path map -------------------------------------------------------------

def discover(inputs: Sequence[str], patterns: Sequence[str]) -> list[Item]:
    """Items for files named directly and for files matching `patterns` under named folders.
    Raises BatchError (GSL006) naming every input that does not exist or holds no match."""
    items, problems, seen = [], [], set()
    for s in inputs:
        p = Path(s)
        real_folders: dict[Path, str] = {}
        if p.is_dir():
            real_folders[p] = os.path.realpath(p)
            found = sorted({f for pat in patterns for f in p.rglob(pat) if f.is_file()})
            if not found:
                problems.append(_diag("GSL006", f"no {' or '.join(patterns)} files in this folder", p))
            pairs = [(f, f.relative_to(p)) for f in found]
        elif p.exists():
            pairs = [(p, Path(p.name))]
        else:
            problems.append(_diag("GSL006", "no such file or folder", p))
            pairs = []
        for f, rel in pairs:
            key = os.path.realpath(f) if f == p else _realpath_below(f, real_folders)
            if key not in seen:  # one file reached twice (a file and its folder) is one item
                seen.add(key)
                items.append(Item(f, rel))
    if problems:
        raise BatchError(problems)
    return items


def _realpath_below(path: Path, real_folders: dict[Path, str]) -> str:
    """os.path.realpath(path) for a path below a folder of `real_folders` (folder → realpath,
    filled as folders are met): a component that is not a link is its name joined to its
    folder's realpath, so a file costs one lstat, and each new folder one, instead of one for
    every component of its path (a dataset's thousands of garment folders share their parents)."""
    folder = real_folders.get(path.parent)
    if folder is None:
        folder = real_folders[path.parent] = _realpath_below(path.parent, real_folders)
    joined = os.path.join(folder, path.name)
    return os.path.realpath(joined) if os.path.islink(joined) else joined


def plan(items: Sequence[Item], output: str | None, outputs: Callable[[Path], Sequence[Path]], *,
         single_file: bool = False, force: bool = False, input_dirs: Iterable[str] = ()) -> list[Task]:
    """The tasks of a batch: each item with its output paths under `output` (mirroring the item's
    relative path), after the checks that must pass before anything is written.

    `outputs(rel)` names an item's outputs relative to the output folder. With `single_file`, one
    input and an `output` that is not a folder name that one file (its first output). Without
    `output`, tasks have no targets (stdout or report-only commands)."""
    if output is None:
        return [Task(it, ()) for it in items]
    out = Path(output)
    if single_file and len(items) == 1 and not out.is_dir() and out.suffix:
        targets = [(out,)]
    else:
        if out.exists() and not out.is_dir():
            raise BatchError([_diag("GSL903", f"-o {out} is a file, but {len(items)} inputs need a folder", out,
                                    help="give -o a folder (it is created when missing)")])
        targets = [tuple(out / o for o in outputs(it.rel)) for it in items]
    problems = []
    owner: dict[Path, Item] = {}
    for it, ts in zip(items, targets):
        for t in ts:
            key = _norm(t)
            if key in owner and owner[key] is not it:
                problems.append(_diag("GSL901", f"{owner[key].src} and {it.src} would both write {t}", t,
                                      help="rename one of them, or run them with different -o folders"))
            owner[key] = it
    if not force:
        sources = {_norm(it.src): it for it in items}
        for key, it in owner.items():
            if key in sources:
                problems.append(_diag("GSL902", f"writing {key} would replace the input {sources[key].src}", key,
                                      help="choose another -o, or pass --force to overwrite the inputs"))
        for d in input_dirs:
            if Path(d).is_dir() and _norm(Path(d)) == _norm(out):
                problems.append(_diag("GSL902", f"-o {out} is the input folder {d}: outputs would mix with and "
                                               f"replace files there", out,
                                      help="choose another -o, or pass --force to write into the input folder"))
    if problems:
        raise BatchError(_unique(problems))
    return [Task(it, ts) for it, ts in zip(items, targets)]


def _norm(p: Path) -> Path:
    return Path(os.path.realpath(p))


def _unique(diags: list[Diagnostic]) -> list[Diagnostic]:
    seen, out = set(), []
    for d in diags:
        if (d.code, d.message) not in seen:
            seen.add((d.code, d.message))
            out.append(d)
    return out


def _diag(code: str, message: str, path: Path, help: str | None = None) -> Diagnostic:
    return replace(make(code, message, help=help), file=str(path))


# --- writing -----------------------------------------------------------------------------------

def remove_stale(paths: Iterable[Path]) -> None:
    """Remove a previous run's whole-run outputs (summary.json) before this run starts, so an
    interrupted rerun never leaves an old summary beside new files."""
    for p in paths:
        try:
            p.unlink()
        except FileNotFoundError:
            pass


# --- running -----------------------------------------------------------------------------------

_worker_fn: Callable[[Task], Outcome] | None = None  # set before the pool forks: workers inherit it


def _worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops the workers
    signal.signal(signal.SIGTERM, _worker_terminated)
    # one BLAS thread per worker: the workers are the parallelism, and OpenBLAS threads that
    # spin-wait beside another worker's cost CPU (lowering with --jobs 2 took 22 % more CPU)
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    # likewise the tokenizers library's Rayon threads (dataset token counts): 22 % more CPU a garment
    os.environ["TOKENIZERS_PARALLELISM"] = "false"


def _worker_terminated(signum, frame) -> None:
    """A worker stopped by the runner (the run was interrupted or failed): what its write set
    left is removed, and it ends without a traceback."""
    remove_pending()
    os._exit(128 + signum)


def _call(arg: tuple[int, Task]) -> tuple[int, Outcome, list[Diagnostic] | None]:
    k, task = arg
    return (k, *_done(_worker_fn, task))


def _done(fn: Callable[[Task], Outcome], task: Task) -> tuple[Outcome, list[Diagnostic] | None]:
    """An item computed and its files written, where it was computed: a worker's hundreds of
    megabytes of meshes never travel back through a pipe. The outcome comes back without its
    files, with the GSL904 diagnostics when they could not be written."""
    out = _guarded(fn, task)
    if out.ok and out.files:
        try:
            write_outcome(task, out)
        except BatchError as e:
            return out, e.diagnostics
        out.files = {}
    return out, None


def _guarded(fn: Callable[[Task], Outcome], task: Task) -> Outcome:
    try:
        return fn(task)
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as e:  # a bug in gslc, not in the input: report it as one failed item, keep going
        d = _diag("GSL905", f"internal error: {type(e).__name__}: {e}", task.item.src,
                  help="this is a bug in gslc; please report it with the input file")
        return Outcome(False, diagnostics=[d])


def outcomes(tasks: Sequence[Task], fn: Callable[[Task], Outcome],
             jobs: int = 1) -> Iterator[tuple[int, Outcome, list[Diagnostic] | None]]:
    """(index, outcome, write errors) per task as they finish (in order with one job), each
    successful outcome's files already written (see `_done`).

    With several jobs, forked worker processes take one item at a time. A worker that dies on an
    item (a segfault in a native library, the kernel's OOM killer) fails that item alone with
    GSL905 and is replaced: multiprocessing.Pool waited for such an item's result for ever."""
    import multiprocessing  # here, not at module level: 20-40 ms of start-up for every command
    from multiprocessing.connection import wait

    global _worker_fn
    if jobs <= 1 or len(tasks) <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        for k, t in enumerate(tasks):
            yield (k, *_done(fn, t))
        return
    _worker_fn = fn
    context = multiprocessing.get_context("fork")
    # largest inputs first: the run does not end waiting on one big garment started last
    queue = collections.deque(sorted(range(len(tasks)), key=lambda k: -_size(tasks[k].item.src)))
    workers = [_Worker(context) for _ in range(min(jobs, len(tasks)))]
    finished = False
    try:
        for w in workers:
            w.take(queue, tasks)
        while any(w.item is not None for w in workers):
            busy = [w for w in workers if w.item is not None]
            ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
            for n, w in enumerate(workers):
                if w.item is None or not ready & {w.conn, w.process.sentinel}:
                    continue
                result = w.result()
                if result is None:  # it died on its item: that item fails, a new worker goes on
                    w.close(stop=True)
                    yield w.item, _died(tasks[w.item], w.process.exitcode), None
                    w = workers[n] = _Worker(context)
                else:
                    yield result
                w.take(queue, tasks)
        finished = True
    finally:
        # interrupted, or a write failed: stop the workers now (they clean up after themselves)
        for w in workers:
            w.close(stop=not finished)
        _worker_fn = None


class _Worker:
    """One forked worker process and the pipe it takes items from and sends outcomes back on."""

    def __init__(self, context):
        self.conn, child = context.Pipe()
        # not daemonic: an item may start a child (readiness lowers self-crossing outlines in a
        # child process the triangulator may crash)
        self.process = context.Process(target=_serve, args=(child,), daemon=False)
        self.process.start()
        child.close()
        self.item: int | None = None

    def take(self, queue: collections.deque, tasks: Sequence[Task]) -> None:
        self.item = queue.popleft() if queue else None
        if self.item is not None:
            self.conn.send((self.item, tasks[self.item]))

    def result(self):
        """The outcome it sent for its item, or None when it died without sending one."""
        try:
            return self.conn.recv() if self.conn.poll() else None
        except (EOFError, OSError):
            return None

    def close(self, stop: bool) -> None:
        if stop:
            self.process.terminate()
        else:
            try:
                self.conn.send(None)
            except OSError:
                pass
        self.process.join()
        self.conn.close()


def _serve(conn) -> None:
    _worker_init()
    while True:
        try:
            message = conn.recv()
        except EOFError:
            return
        if message is None:
            return
        conn.send(_call(message))


def _died(task: Task, exitcode: int | None) -> Outcome:
    if exitcode is not None and exitcode < 0:
        try:
            how = f"signal {-exitcode}, {signal.Signals(-exitcode).name}"
        except ValueError:
            how = f"signal {-exitcode}"
    else:
        how = f"exit status {exitcode}"
    return Outcome(False, diagnostics=[_diag(
        "GSL905", f"internal error: the worker process died on this input ({how})", task.item.src,
        help="this is a bug in gslc or a library it uses; please report it with the input file")])


def _size(path: Path) -> int:
    try:
        return path.stat().st_size
    except OSError:
        return 0


class Progress:
    """A tqdm bar on stderr (when on and more than one item) that diagnostics can print past;
    its postfix counts the failed items, named `failures`."""

    def __init__(self, total: int, what: str, on: bool, unit: str = " files", failures: str = "failed"):
        self.bar, self.failures = None, failures
        if on and total > 1:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=what, unit=unit, file=sys.stderr, dynamic_ncols=True, leave=False)

    def write(self, text: str) -> None:
        if self.bar is not None:
            self.bar.clear()
        sys.stderr.write(text if text.endswith("\n") else text + "\n")
        if self.bar is not None:
            self.bar.refresh()

    def step(self, failed: int) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(f"{failed} {self.failures}", refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def pending(tasks: Sequence[Task], skip_existing: bool) -> tuple[list[Task], int]:
    """(tasks still to do, how many an earlier run completed): with `skip_existing`, a task whose
    last target exists is done (write_set renames it last)."""
    todo = [t for t in tasks if not (skip_existing and t.targets and t.targets[-1].exists())]
    return todo, len(tasks) - len(todo)


@contextlib.contextmanager
def interruptible():
    """SIGTERM raises Interrupted (a KeyboardInterrupt) in the main thread for the duration, so
    every `finally` and atomic-write cleanup runs as on Ctrl-C; whatever a write set left is
    removed on the way out. (Signals can only be set in the main thread: elsewhere the previous
    disposition stays.)"""
    previous = None
    if threading.current_thread() is threading.main_thread():
        def on_term(signum, frame):
            raise Interrupted(signum)

        previous = signal.signal(signal.SIGTERM, on_term)
    try:
        yield
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        remove_pending()


def write_outcome(task: Task, out: Outcome) -> None:
    """Write an outcome's files as one set (its task's last target last); GSL904 when that fails."""
    stray = set(out.files) - set(task.targets)
    if stray:
        raise RuntimeError(f"outputs outside the plan: {sorted(map(str, stray))}")
    try:
        write_set(out.files, task.targets)
    except OSError as e:
        target = e.filename or (task.targets[0] if task.targets else task.item.src)
        raise BatchError([_diag("GSL904", f"cannot write {target}: {e.strerror or e}", Path(target))]) from None


def run(tasks: Sequence[Task], fn: Callable[[Task], Outcome], *, jobs: int = 1, what: str = "",
        quiet: bool = False, skip_existing: bool = False,
        report: Callable[[Task, Outcome, Callable[[str], None]], None] | None = None,
        on_stdout: Callable[[str], None] | None = None) -> Summary:
    """Run `fn` over `tasks`, writing each successful outcome's files, and count.

    `report(task, outcome, write)` prints an item's diagnostics (through `write`, which keeps the
    progress bar intact); `on_stdout` receives `Outcome.stdout`. Raises BatchError when an output
    cannot be written (nothing is converted past that point) and Interrupted on SIGTERM
    (KeyboardInterrupt on SIGINT) after cleaning up."""
    todo, skipped = pending(tasks, skip_existing)
    summary = Summary(inputs=len(tasks), skipped=skipped)
    progress = Progress(len(todo), what, on=sys.stderr.isatty() and not quiet)
    try:
        with interruptible():
            for k, out, write_errors in outcomes(todo, fn, jobs):
                task = todo[k]
                if report is not None:
                    report(task, out, progress.write)
                if write_errors:
                    raise BatchError(write_errors)
                if out.ok:
                    if out.stdout is not None and on_stdout is not None:
                        on_stdout(out.stdout)
                    summary.count(out)
                else:
                    summary.fail(task.item.src, out.diagnostics)
                progress.step(summary.failed)
    finally:
        progress.close()
    return summary


def failure_table(summary: Summary, limit: int = 20) -> str:
    """The end-of-run table of failed inputs (the first error of each)."""
    if not summary.failures:
        return ""
    lines = [f"{summary.failed} failed:"]
    lines += [f"  {p}: {e}" for p, e in summary.failures[:limit]]
    if len(summary.failures) > limit:
        lines.append(f"  … and {len(summary.failures) - limit} more")
    return "\n".join(lines)
