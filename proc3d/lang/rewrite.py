"""Edits of PCG text that keep every other byte: the defaults of `in` lines (Set as defaults in the
editor, a parametric LLM edit). Positions come from the parser, so comments, spacing and odd line
breaks (a form feed, \\x85) stay exactly where they were."""

from __future__ import annotations

from collections.abc import Mapping

from proc3d.diagnostics import Source
from proc3d.ir.core import Value, format_value
from proc3d.lang import ast
from proc3d.lang.parser import parse_source


def with_defaults(text: str, values: Mapping[str, Value], filename: str = "<input>") -> str:
    """`text` with the default literal of each `in` line named in `values` replaced by its value."""
    bom = "\ufeff" if text.startswith("\ufeff") else ""  # Source drops it; positions count from after it
    text = text[len(bom) :]
    module = parse_source(Source(text, filename))
    starts = [0]
    for i, ch in enumerate(text):
        if ch == "\n":  # only \n ends a line, as the lexer counts (diagnostics.source_lines)
            starts.append(i + 1)
    edits = []
    for stmt in module.statements:
        if isinstance(stmt, ast.Param) and stmt.name in values:
            span = stmt.default.span
            begin = starts[span.line - 1] + span.col - 1
            end = starts[span.end_line - 1] + span.end_col - 1
            edits.append((begin, end, format_value(values[stmt.name])))
    for begin, end, literal in sorted(edits, reverse=True):
        text = text[:begin] + literal + text[end:]
    return bom + text
