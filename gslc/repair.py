"""Library entry point of `gslc repair`, `gslc lint --fix` and `gslc check`.

Repair reads a document the way the reader would, but in recover mode when the reader rejects
it (unreadable panels and stitches left out, missing fields defaulted: `read_document`), runs
the repair passes to a fixed point, and prints the canonical text when the analysis passes
find no error in the result. Readiness asks the two questions of the PatternGSL paper:
simulator-ready as given (strict), and simulator-ready after deterministic repair.

Simulator-ready: the text parses, neither the reader nor the analysis passes report an error,
and the garment lowers (`gslc.lower.lower`, when importable) to a mesh without degenerate
triangles.
"""
from __future__ import annotations

import multiprocessing
from dataclasses import dataclass, field, replace

import numpy as np

from .diagnostics import Diagnostic, Severity, has_errors, make
from .document import print_gsl, read_document
from .ir import Garment
from .parse import ParseResult, parse, read_file
from . import passes as pass_manager

# reader errors that leave the item readable and that printing the IR rewrites away
_REWRITTEN = {
    "GSL201": "counts recomputed",
    "GSL202": "ids renumbered",
    "GSL204": "samples removed",
    "GSL205": "samples recomputed from the params",
    "GSL207": "side set from t_z",
}
DEGENERATE_HEIGHT = 1e-3  # a triangle whose height is below this fraction of its longest side
LOWERING_TIMEOUT_S = 120


@dataclass
class RepairResult:
    parsed: ParseResult
    garment: Garment | None  # the repaired canonical garment; None when nothing could be read
    changes: list[Diagnostic] = field(default_factory=list)  # what reading and the repairs changed
    remaining: list[Diagnostic] = field(default_factory=list)  # analysis diagnostics of the result
    text: str | None = None  # canonical text of the result, when it has no error left

    @property
    def ok(self) -> bool:
        return self.text is not None


def recovered_garment(parsed: ParseResult) -> tuple[Garment | None, list[Diagnostic]]:
    """The garment repair starts from, and what reading it changed. A document with reader
    errors, or with samples that disagree with their curve (GSL208: recover mode refits the
    curve when its samples agree among themselves), is read again in recover mode."""
    # curves the reader itself fitted to their samples (params missing or unusable)
    fitted = [make("GSL608", d.message, d.path, fix=d.fix) for d in parsed.diagnostics if d.code == "GSL209"]
    if parsed.garment is not None and not has_errors(parsed.diagnostics) and \
            not any(d.code == "GSL208" for d in parsed.diagnostics):
        return parsed.garment, fitted
    if parsed.document is None:
        return None, []
    result = read_document(parsed.document, recover=True)
    rewritten = [make("GSL607", f"{d.code}: {d.message}", d.path, fix=_REWRITTEN[d.code])
                 for d in parsed.diagnostics if d.severity is Severity.ERROR and d.code in _REWRITTEN]
    return result.garment, list(result.recovered) + rewritten + fitted


def repair_parsed(parsed: ParseResult, passes: list[str] | None = None) -> RepairResult:
    g, changes = recovered_garment(parsed)
    if g is None:
        return RepairResult(parsed, None, changes)
    g, fixes = pass_manager.repair(g, passes)
    remaining = pass_manager.run_analysis(g, passes)
    text = None if has_errors(remaining) else print_gsl(g)
    file = parsed.filename
    return RepairResult(parsed, g, [replace(d, file=file) for d in changes + fixes],
                        [replace(d, file=file) for d in remaining], text)


def repair_text(source: str | bytes, filename: str | None = None, passes: list[str] | None = None) -> RepairResult:
    return repair_parsed(parse(source, filename), passes)


def repair_file(path, passes: list[str] | None = None) -> RepairResult:
    return repair_parsed(read_file(path), passes)


# ------------------------------------------------------------------------------ readiness

def lowering_available() -> bool:
    try:
        from .lower import lower  # noqa: F401
    except ImportError:
        return False
    return True


def lowering_errors(g: Garment, isolate: bool = False) -> list[Diagnostic]:
    """Errors of lowering the garment: the lowering's own (LoweringError), an exception, or
    degenerate triangles (GSL412). Empty when `gslc.lower` is not importable. `isolate` lowers
    in a child process, for outlines that cross themselves (GSL411): the triangulator is C code
    that can crash the process on such input."""
    if isolate and "fork" in multiprocessing.get_all_start_methods():
        return _lowering_errors_in_child(g)
    try:
        from .lower import LoweringError, lower
    except ImportError:
        return []
    try:
        mesh = lower(g)
    except LoweringError as e:
        return [d for d in e.diagnostics if d.severity is Severity.ERROR] or \
            [make("GSL412", f"lowering failed: {e}", ())]
    except Exception as e:  # the lowering is another stage: report its failure, keep going
        return [make("GSL412", f"lowering raised {type(e).__name__}: {e}", ())]
    bad = degenerate_faces(mesh.faces, mesh.face_rest)
    if not len(bad):
        return []
    names = sorted({mesh.panel_names[k] for k in mesh.face_panel[bad]})
    return [make("GSL412", f"{len(bad)} degenerate triangle{'s' if len(bad) > 1 else ''} in the lowered mesh "
                           f"(panels {', '.join(repr(n) for n in names)})", ())]


def _send_lowering_errors(g: Garment, conn) -> None:
    import faulthandler

    faulthandler.disable()  # a crash here is expected and reported by the parent (GSL412)
    conn.send(lowering_errors(g))
    conn.close()


def _lowering_errors_in_child(g: Garment) -> list[Diagnostic]:
    ctx = multiprocessing.get_context("fork")
    receive, send = ctx.Pipe(duplex=False)
    child = ctx.Process(target=_send_lowering_errors, args=(g, send), daemon=True)
    child.start()
    send.close()
    try:
        result = receive.recv() if receive.poll(LOWERING_TIMEOUT_S) else None
    except EOFError:  # the child died before answering
        result = None
    child.join(5)
    if child.is_alive():
        child.kill()
        child.join()
    if result is not None:
        return result
    code = child.exitcode
    if code is None:
        why = f"lowering did not finish within {LOWERING_TIMEOUT_S} s"
    else:
        why = f"lowering crashed (signal {-code})" if code < 0 else f"lowering exited with code {code}"
    return [make("GSL412", why, ())]


def degenerate_faces(faces: np.ndarray, face_rest: np.ndarray) -> np.ndarray:
    """Indices of faces with a repeated corner or a height below DEGENERATE_HEIGHT of their
    longest side (in the flat pattern, where rest lengths are defined)."""
    if not len(faces):
        return np.zeros(0, dtype=np.int64)
    repeated = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 0] == faces[:, 2])
    a, b, c = face_rest[:, 0], face_rest[:, 1], face_rest[:, 2]
    u, v = b - a, c - a
    area2 = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    longest = np.max(np.stack([np.hypot(*u.T), np.hypot(*v.T), np.hypot(*(c - b).T)]), axis=0)
    flat = area2 <= DEGENERATE_HEIGHT * longest ** 2
    return np.nonzero(repeated | flat)[0]


@dataclass
class Readiness:
    filename: str | None
    strict_blockers: list[Diagnostic]  # errors of the document as given
    repaired_blockers: list[Diagnostic]  # errors left after repair
    changes: list[Diagnostic]  # what the repair changed

    @property
    def strict_ready(self) -> bool:
        return not self.strict_blockers

    @property
    def repaired_ready(self) -> bool:
        return not self.repaired_blockers


def _errors(diags) -> list[Diagnostic]:
    return [d for d in diags if d.severity is Severity.ERROR]


def _blockers(g: Garment, analysis: list[Diagnostic], lower: bool) -> list[Diagnostic]:
    errors = _errors(analysis)
    if not errors and lower:
        errors = lowering_errors(g, isolate=any(d.code == "GSL411" for d in analysis))
    return errors


def strict_blockers(parsed: ParseResult, passes: list[str] | None = None, lower: bool = True) -> list[Diagnostic]:
    if parsed.garment is None or has_errors(parsed.diagnostics):
        return _errors(parsed.diagnostics)
    return _blockers(parsed.garment, pass_manager.run_analysis(parsed.garment, passes), lower)


def readiness(parsed: ParseResult, passes: list[str] | None = None, lower: bool = True,
              repair: bool = True) -> Readiness:
    """Strict readiness of the document as given and, unless `repair` is false, readiness of
    its repair (with repair off, the second equals the first)."""
    strict = strict_blockers(parsed, passes, lower)
    if not repair or not strict:
        return Readiness(parsed.filename, strict, strict, [])
    result = repair_parsed(parsed, passes)
    blockers = strict if result.garment is None else _blockers(result.garment, result.remaining, lower)
    return Readiness(parsed.filename, strict, blockers, result.changes)
