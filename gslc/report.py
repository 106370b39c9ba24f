"""Diagnostics as text (ruff/rustc style), JSON, or SARIF 2.1.0."""
from __future__ import annotations

import json

from .diagnostics import CODES, Diagnostic


def format_text(d: Diagnostic, source: str | None = None, color: bool = False) -> str:
    loc = d.file or "<stdin>"
    if d.span:
        loc += f":{d.span.line}:{d.span.column}"
    sev = d.severity.value
    if color:
        c = {"error": "31", "warning": "33", "info": "36"}[sev]
        sev = f"\x1b[1;{c}m{sev}\x1b[0m"
    lines = [f"{loc}: {sev}[{d.code}]: {d.message}"]
    if source and d.span and d.span.line >= 1:
        src_lines = source.split("\n")
        if d.span.line <= len(src_lines):
            text = src_lines[d.span.line - 1]
            start = d.span.column - 1
            # long canonical lines: show a window around the column
            lo = max(0, start - 40)
            shown = text[lo:lo + 100]
            width = max(1, min(d.span.end_column - d.span.column if d.span.end_line == d.span.line else 1,
                               len(shown) - (start - lo)))
            prefix = "…" if lo else ""
            lines.append(f"  {d.span.line:>4} | {prefix}{shown}")
            lines.append(f"       | {' ' * (len(prefix) + start - lo)}{'^' * width}")
    if d.help:
        lines.append(f"  help: {d.help}")
    if d.fix:
        lines.append(f"  fix: {d.fix}")
    return "\n".join(lines)


def format_json(diags: list[Diagnostic]) -> str:
    return json.dumps([d.to_json() for d in diags], indent=2) + "\n"


def format_sarif(diags: list[Diagnostic], version: str) -> str:
    used = sorted({d.code for d in diags})
    rules = [{"id": c, "name": CODES[c].title.replace(" ", "-"),
              "shortDescription": {"text": CODES[c].title},
              "fullDescription": {"text": CODES[c].explanation},
              "helpUri": f"docs/diagnostics.md#{c.lower()}",
              "defaultConfiguration": {"level": _level(CODES[c].severity.value)}} for c in used]
    results = []
    for d in diags:
        loc = {"physicalLocation": {"artifactLocation": {"uri": d.file or "stdin"}}}
        if d.span:
            loc["physicalLocation"]["region"] = {
                "startLine": d.span.line, "startColumn": d.span.column,
                "endLine": d.span.end_line, "endColumn": d.span.end_column}
        msg = d.message + (f" (help: {d.help})" if d.help else "")
        results.append({"ruleId": d.code, "level": _level(d.severity.value),
                        "message": {"text": msg}, "locations": [loc]})
    sarif = {"$schema": "https://json.schemastore.org/sarif-2.1.0.json", "version": "2.1.0",
             "runs": [{"tool": {"driver": {"name": "gslc", "version": version, "rules": rules}},
                       "results": results}]}
    return json.dumps(sarif, indent=2) + "\n"


def _level(sev: str) -> str:
    return {"error": "error", "warning": "warning", "info": "note"}[sev]
