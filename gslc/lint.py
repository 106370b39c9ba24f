"""Library entry point of `gslc lint`: parse, check, and run the analysis passes."""
from __future__ import annotations

from dataclasses import dataclass, field, replace

from .diagnostics import Diagnostic, has_errors, make
from .document import compact_text, print_gsl
from .ir import Garment
from .parse import ParseResult, attach_spans, parse, read_file


@dataclass
class LintResult:
    parsed: ParseResult
    diagnostics: list[Diagnostic] = field(default_factory=list)

    @property
    def garment(self) -> Garment | None:
        return self.parsed.garment

    @property
    def has_errors(self) -> bool:
        return has_errors(self.diagnostics)


def lint_parsed(parsed: ParseResult, passes: list[str] | None = None) -> LintResult:
    """Diagnostics of a parsed document: reader diagnostics, then the analysis passes."""
    diags = list(parsed.diagnostics)
    g = parsed.garment
    if g is not None and not has_errors(diags):
        from .passes import run_analysis

        extra = run_analysis(g, passes)
        if extra:
            diags += [replace(d, file=parsed.filename) for d in attach_spans(parsed.text, extra)]
        if not diags:
            canonical = print_gsl(g)  # the compact layout is the same text without whitespace
            if parsed.text not in (canonical, compact_text(canonical)):
                diags.append(replace(make("GSL302", "the document is not in canonical layout", (),
                                          help="run `gslc fmt` to rewrite it"), file=parsed.filename))
    return LintResult(parsed, diags)


def lint_text(source: str | bytes, filename: str | None = None, passes: list[str] | None = None) -> LintResult:
    return lint_parsed(parse(source, filename), passes)


def lint_file(path, passes: list[str] | None = None) -> LintResult:
    return lint_parsed(read_file(path), passes)
