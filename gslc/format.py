"""Library entry point of `gslc fmt`: any valid JSON spelling of a GSL document → its
canonical text (rounded to the canonical precision, samples recomputed from parameters)."""
from __future__ import annotations

from dataclasses import dataclass

from .diagnostics import Diagnostic, has_errors
from .document import print_gsl
from .parse import parse
from .quantize import quantize


@dataclass
class FormatResult:
    source: str
    text: str | None  # None when the document has errors and cannot be formatted
    diagnostics: list[Diagnostic]
    filename: str | None = None


def format_source(source: str | bytes, filename: str | None = None, compact: bool = False) -> FormatResult:
    parsed = parse(source, filename)
    if parsed.garment is None or has_errors(parsed.diagnostics):
        return FormatResult(parsed.text, None, parsed.diagnostics, filename)
    return FormatResult(parsed.text, print_gsl(quantize(parsed.garment), compact=compact),
                        parsed.diagnostics, filename)
