"""Text → IR with diagnostics that point into the source.

The fast path reads well-formed JSON with `json.loads` and builds the IR from it; the Lark
JSON grammar re-parses the text only when something must be reported (a syntax error's
expectations, or the spans of diagnostics on well-formed input).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path

import lark

from . import grammar
from .diagnostics import Diagnostic, Span, has_errors, make
from .document import read_document
from .ir import Garment


@dataclass
class ParseResult:
    text: str
    garment: Garment | None
    diagnostics: list[Diagnostic] = field(default_factory=list)
    document: object = None  # the parsed JSON value, when the text is JSON
    filename: str | None = None

    @property
    def ok(self) -> bool:
        return self.garment is not None and not has_errors(self.diagnostics)


class _DuplicateKey(Exception):
    pass


def _pairs_no_duplicates(pairs):
    d = dict(pairs)
    if len(d) != len(pairs):
        raise _DuplicateKey
    return d


def _reject_constant(name):
    raise ValueError(name)


def decode_bytes(data: bytes) -> tuple[str | None, Diagnostic | None]:
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        col = e.start - (data.rfind(b"\n", 0, e.start) + 1) + 1
        d = make("GSL003", f"invalid UTF-8 byte 0x{data[e.start]:02x} at byte {e.start}", ())
        return None, d.with_span(Span(line, col, line, col + 1, e.start, e.start + 1))
    return text.removeprefix("\ufeff"), None


def parse(source: str | bytes, filename: str | None = None) -> ParseResult:
    """Parse a GSL document: never raises on any input; every problem is a Diagnostic."""
    result = _parse(source, filename)
    result.filename = filename
    return result


def _parse(source: str | bytes, filename: str | None) -> ParseResult:
    if isinstance(source, bytes):
        text, err = decode_bytes(source)
        if err is not None:
            return ParseResult("", None, [replace(err, file=filename)])
    else:
        text = source
    try:
        doc = json.loads(text, object_pairs_hook=_pairs_no_duplicates, parse_constant=_reject_constant)
    except (_DuplicateKey, ValueError, RecursionError) as e:
        return _slow_path(text, filename, e)
    result = read_document(doc, may_have_bools="true" in text or "false" in text)
    diags = result.diagnostics
    if diags:
        diags = attach_spans(text, diags)
    return ParseResult(text, result.garment, [replace(d, file=filename) for d in diags], doc, filename)


def attach_spans(text: str, diags: list[Diagnostic]) -> list[Diagnostic]:
    """Resolve each diagnostic's JSON path to a source span (one Lark parse for all)."""
    try:
        root = grammar.span_tree(text)
    except (lark.exceptions.LarkError, RecursionError):
        return diags
    return [d if d.span is not None else d.with_span(grammar.locate(root, d.path)) for d in diags]


def _slow_path(text: str, filename, json_error: Exception) -> ParseResult:
    try:
        root = grammar.span_tree(text)
    except lark.exceptions.LarkError as e:
        return ParseResult(text, None, [replace(grammar.syntax_diagnostic(e, text), file=filename)])
    except RecursionError:
        return ParseResult(text, None, [replace(make("GSL007", "the document nests too deeply", ()), file=filename)])
    if isinstance(json_error, _DuplicateKey):
        diags = [make("GSL004", f"duplicate key {path[-1]!r}", path,
                      help="keep one of the two values").with_span(span)
                 for path, span in grammar.duplicate_keys(root)]
        return ParseResult(text, None, [replace(d, file=filename) for d in diags])
    if isinstance(json_error, RecursionError):
        return ParseResult(text, None, [replace(make("GSL007", "the document nests too deeply", ()), file=filename)])
    # json rejected what the Lark JSON grammar accepts: report json's own position
    msg = str(json_error)
    return ParseResult(text, None, [replace(make("GSL001", f"invalid JSON: {msg}", ()), file=filename)])


def read_file(path: str | Path) -> ParseResult:
    """Parse a file; an unreadable file is a GSL006 diagnostic, not an exception."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        return ParseResult("", None, [replace(make("GSL006", f"cannot read {p}: {e.strerror or e}", ()), file=str(p))],
                           filename=str(p))
    return parse(data, str(p))
