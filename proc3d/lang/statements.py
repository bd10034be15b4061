"""Parsing statement by statement, with each statement's tree remembered: the editor's live loop.

A keystroke changes one line of a program, and Lark's LALR loop (about 3 µs a character) would
parse all of it again: 32 ms for a 100-line, 10 KB program, a third of a keystroke's budget. PCG is
a statement a line (a newline inside () or [] or after a `\\` does not end one), so the text is cut
at the newlines that end statements, each piece is parsed alone at its line, and its syntax tree is
kept, keyed by its text. Found again at another line (a line was added above it), its spans are
moved there, which costs a third of parsing it.

Only programs that parse are handled here: a piece that does not parse sends the whole text back
to the ordinary parser, whose error recovery and messages are unchanged. The result is the same
Module the whole-text parse gives, spans included (tests/test_parser.py holds them to it).
"""

from __future__ import annotations

import dataclasses
import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

from proc3d.diagnostics import Span
from proc3d.lang import ast

CACHED_STATEMENTS = 8192  # distinct statement texts kept (a few MB at most)

Parse = Callable[[str, int], tuple[ast.Stmt, ...] | None]  # (piece, its first line) -> its statements


def statement_starts(text: str) -> list[tuple[int, int]]:
    """(offset, line) where each statement's text starts: after a newline outside brackets,
    strings, comments and `\\` continuations, as the lexer and the bracket post-lexer read them."""
    starts = [(0, 1)]
    depth = 0
    line = 1
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        if ch == '"':  # a string: to its closing quote (a newline ends a broken one, as for the lexer)
            i += 1
            while i < n and text[i] not in '"\n':
                i += 2 if text[i] == "\\" else 1
            if i < n and text[i] == "\n":
                continue
        elif ch == "#":  # a comment: to the end of the line (a `\` in it continues nothing)
            end = text.find("\n", i)
            i = n if end < 0 else end
            continue
        elif ch == "\\":
            j = i + 1
            while j < n and text[j] in " \t":
                j += 1
            if j < n and text[j] == "\r":
                j += 1
            if j < n and text[j] == "\n":  # a continuation: the statement goes on
                line += 1
                i = j + 1
                continue
        elif ch in "([":
            depth += 1
        elif ch in ")]":
            depth = max(0, depth - 1)  # as the post-lexer: an extra closer is the parser's to refuse
        elif ch == "\n":
            line += 1
            if depth == 0:
                starts.append((i + 1, line))
        i += 1
    return starts


def parse_statements(text: str, parse_piece: Parse) -> tuple[ast.Stmt, ...] | None:
    """The statements of `text`, or None when a piece does not parse (then parse the whole)."""
    out: list[ast.Stmt] = []
    starts = statement_starts(text)
    ends = [offset for offset, _ in starts[1:]] + [len(text)]
    for (offset, line), end in zip(starts, ends, strict=True):
        piece = text[offset:end]
        if _blank(piece):
            continue
        found = _known(piece, line, parse_piece)
        if found is None:
            return None
        out += found
    return tuple(out)


_KNOWN: OrderedDict[str, tuple[int, tuple[ast.Stmt, ...]]] = OrderedDict()  # piece -> (line, statements)
_LOCK = threading.Lock()


def forget() -> None:
    """Drop every remembered statement (benchmarks of a cold parse)."""
    with _LOCK:
        _KNOWN.clear()


def _known(piece: str, line: int, parse_piece: Parse) -> tuple[ast.Stmt, ...] | None:
    with _LOCK:
        hit = _KNOWN.get(piece)
        if hit is not None:
            _KNOWN.move_to_end(piece)
    if hit is not None and hit[0] == line:
        return hit[1]
    found = _moved(hit[1], line - hit[0]) if hit is not None else parse_piece(piece, line)
    if found is not None:
        with _LOCK:
            _KNOWN[piece] = (line, found)
            if len(_KNOWN) > CACHED_STATEMENTS:
                _KNOWN.popitem(last=False)
    return found


def _blank(piece: str) -> bool:
    return all(not s or s.startswith("#") for s in (part.strip(" \t\f\r") for part in piece.split("\n")))


def _moved(node: Any, lines: int) -> Any:
    """`node` with every span `lines` further down (a frozen tree: rebuilt, field by field)."""
    if isinstance(node, Span):
        return Span(node.line + lines, node.col, node.end_line + lines, node.end_col)
    if isinstance(node, tuple):
        return tuple(_moved(x, lines) for x in node)
    if dataclasses.is_dataclass(node) and not isinstance(node, type):
        return type(node)(**{f.name: _moved(getattr(node, f.name), lines) for f in dataclasses.fields(node)})
    return node
