"""Diagnostics: every error a user can cause, with a code, a place, the source line and a hint.

Rendering follows rustc:

    error[PCG012]: unknown node 'cylnder'
     --> chair.pcg:7:9
      |
    7 | legs = cylnder(radius=0.1)
      |        ^^^^^^^
      = help: did you mean 'cylinder'?

The catalogue of codes lives in `proc3d.errors`; this module only carries and renders them.
"""

from __future__ import annotations

import bisect
import difflib
import functools
from collections.abc import Container, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Literal

Severity = Literal["error", "warning"]


@dataclass(frozen=True)
class Span:
    """A half-open source range; lines and columns are 1-based, `end_col` is exclusive."""

    line: int
    col: int
    end_line: int
    end_col: int

    @staticmethod
    def point(line: int, col: int) -> Span:
        return Span(line, col, line, col + 1)

    def merge(self, other: Span) -> Span:
        start = min((self.line, self.col), (other.line, other.col))
        end = max((self.end_line, self.end_col), (other.end_line, other.end_col))
        return Span(start[0], start[1], end[0], end[1])


def source_lines(text: str) -> list[str]:
    """The lines of PCG text as the lexer counts them: only `\n` ends a line (a `\r` before it
    belongs to the line break). str.splitlines also splits at \r, \v, \f, \x1c-\x1e, \x85,
    \u2028 and \u2029, which the lexer takes as ordinary characters, so every line number that
    becomes text goes through here. A final newline ends the last line; it starts no new one."""
    lines = text.split("\n")
    if len(lines) > 1 and lines[-1] == "":
        lines.pop()
    return [line[:-1] if line.endswith("\r") else line for line in lines]


@dataclass(frozen=True)
class Source:
    """The text being compiled and the name it is reported under.

    A leading UTF-8 byte-order mark (which some editors write) is dropped here, the one place every
    text passes through, so a file, standard input and the API read the same program."""

    text: str
    filename: str = "<input>"

    def __post_init__(self) -> None:
        if self.text.startswith("\ufeff"):
            object.__setattr__(self, "text", self.text[1:])

    @functools.cached_property
    def lines(self) -> list[str]:
        return source_lines(self.text)

    def line_text(self, line: int) -> str:
        lines = self.lines
        return lines[line - 1] if 0 < line <= len(lines) else ""


@dataclass(frozen=True)
class Diagnostic:
    code: str
    message: str
    span: Span | None = None
    help: str | None = None
    severity: Severity = "error"
    notes: tuple[str, ...] = ()

    def to_dict(self, source: Source | None = None) -> dict[str, object]:
        out: dict[str, object] = {"code": self.code, "severity": self.severity, "message": self.message}
        if source is not None:
            out["file"] = source.filename
        if self.span is not None:
            out |= {
                "line": self.span.line,
                "col": self.span.col,
                "end_line": self.span.end_line,
                "end_col": self.span.end_col,
            }
        if self.help:
            out["help"] = self.help
        if self.notes:
            out["notes"] = list(self.notes)
        return out

    def render(self, source: Source | None) -> str:
        head = f"{self.severity}[{self.code}]: {_visible(self.message)}"
        filename = _visible(source.filename if source else "<input>", keep="")
        if self.span is None:
            lines = [head, f" --> {filename}"]
            gutter = " "
        else:
            num = str(self.span.line)
            gutter = " " * len(num)
            lines = [head, f"{gutter}--> {filename}:{self.span.line}:{self.span.col}"]
            text = source.line_text(self.span.line) if source else ""
            if text:
                end = self.span.end_col if self.span.end_line == self.span.line else len(text) + 1
                shown, col, end = _window(text, self.span.col, min(end, len(text) + 1))
                lines += [
                    f"{gutter} |",
                    f"{num} | {shown}",
                    f"{gutter} | {' ' * (col - 1)}{'^' * max(1, end - col)}",
                ]
        for note in self.notes:
            lines.append(f"{gutter} = note: {_visible(note)}")
        if self.help:
            lines.append(f"{gutter} = help: {_visible(self.help)}")
        return "\n".join(lines)


_WHOLE = 240  # a source line up to this long is quoted whole
_WINDOW = 160  # characters of a longer one shown around the diagnostic's column


def _window(text: str, col: int, end: int) -> tuple[str, int, int]:
    """The part of a source line to quote, and the span's columns in it. Tabs would misalign the
    caret, and a \r or \f would garble the terminal: every unprintable character shows as one
    space, so the caret stays under its column. A line longer than _WHOLE is cut around the
    column, with `…` where it was cut."""
    shown = "".join(c if c.isprintable() else " " for c in text)
    if len(shown) <= _WHOLE:
        return shown, col, end
    start = max(0, min(col - 1 - _WINDOW // 5, len(shown) - _WINDOW))
    stop = start + _WINDOW
    lead = "…" if start > 0 else ""
    tail = "…" if stop < len(shown) else ""
    shift = start - len(lead)
    return lead + shown[start:stop] + tail, col - shift, min(end, stop + 1) - shift


def _visible(text: str, keep: str = "\n") -> str:
    """Text for a terminal: unprintable characters (escape sequences, \r) as Python escapes."""
    if text.isprintable():
        return text
    return "".join(
        c if c.isprintable() or c in keep else c.encode("unicode_escape", "backslashreplace").decode("ascii")
        for c in text
    )


@dataclass
class Diagnostics:
    """Collects diagnostics so that one run reports several errors."""

    source: Source | None = None
    items: list[Diagnostic] = field(default_factory=list)
    _seen: set[Diagnostic] = field(default_factory=set, repr=False)  # a set: 20,000 warnings stay linear

    def add(self, diag: Diagnostic) -> None:
        if diag not in self._seen:
            self._seen.add(diag)
            self.items.append(diag)

    def error(self, code: str, message: str, span: Span | None = None, help: str | None = None) -> None:
        self.add(Diagnostic(code, message, span, help))

    def warning(self, code: str, message: str, span: Span | None = None, help: str | None = None) -> None:
        self.add(Diagnostic(code, message, span, help, severity="warning"))

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.items if d.severity == "error"]

    @property
    def warnings(self) -> list[Diagnostic]:
        return [d for d in self.items if d.severity == "warning"]

    def raise_if_errors(self) -> None:
        if self.errors:
            raise PCGError(self.sorted(), self.source)

    def sorted(self) -> list[Diagnostic]:
        def key(d: Diagnostic) -> tuple[int, int, str]:
            return (d.span.line, d.span.col, d.code) if d.span else (0, 0, d.code)

        return sorted(self.items, key=key)


class PCGError(Exception):
    """Raised for any user-caused error. Carries the structured diagnostics."""

    def __init__(self, diagnostics: Sequence[Diagnostic], source: Source | None = None) -> None:
        self.diagnostics = list(diagnostics)
        self.source = source
        super().__init__(f"{len(self.diagnostics)} diagnostics")  # rendered only when shown: see __str__

    def __str__(self) -> str:
        return self.render()

    @property
    def codes(self) -> list[str]:
        return [d.code for d in self.diagnostics]

    def render(self) -> str:
        return render_all(self.diagnostics, self.source)

    def to_dicts(self) -> list[dict[str, object]]:
        return [d.to_dict(self.source) for d in self.diagnostics]


def render_all(diags: Iterable[Diagnostic], source: Source | None) -> str:
    return "\n\n".join(d.render(source) for d in diags)


def merged(warnings: tuple[Diagnostic, ...], more: Iterable[Diagnostic]) -> tuple[Diagnostic, ...]:
    """`warnings` followed by those of `more` it does not hold yet (in linear time)."""
    seen = set(warnings)
    out = list(warnings)
    for w in more:
        if w not in seen:
            seen.add(w)
            out.append(w)
    return tuple(out)


def too_deep(span: Span | None, hint: str = "split it into named steps, one per line") -> Diagnostic:
    """PCG008, wherever nesting outgrows Python's recursion (parsing, lowering, passes, emitters)."""
    return Diagnostic("PCG008", "expression nested too deeply", span, hint)


def did_you_mean(name: str, candidates: Iterable[str]) -> str | None:
    """A 'did you mean' hint for a misspelt name, or None when nothing is close."""
    return NameIndex(candidates).suggest(name)


class NameIndex:
    """Names to suggest from, found in time independent of how many there are.

    difflib compares a name with every candidate; a program with 3,000 misspelt names among 3,000
    defined ones made that 9 million comparisons. A typo usually keeps either the start or the end
    of the name, so only the neighbours of `name` in two sorted orders (by the name, and by the name
    reversed) are compared: at most 4 * NEIGHBOURS candidates per lookup, found by bisection."""

    NEIGHBOURS = 5
    MAX_LENGTH = 64  # longer names get no suggestion: nobody misspells a 5,000-character name

    def __init__(self, names: Iterable[str]) -> None:
        unique = set(names)
        self.forward = sorted(unique)
        self.backward = sorted(n[::-1] for n in unique)

    def suggest(self, name: str, allowed: Container[str] | None = None) -> str | None:
        """The hint for `name`, among the indexed names that are in `allowed` (all if None)."""
        if len(name) > self.MAX_LENGTH:
            return None
        if len(self.forward) <= 4 * self.NEIGHBOURS:
            near = set(self.forward)  # few enough to compare with all of them
        else:
            near = {*self._around(self.forward, name), *(n[::-1] for n in self._around(self.backward, name[::-1]))}
        pool = sorted(n for n in near if n != name and (allowed is None or n in allowed))
        matches = difflib.get_close_matches(name, pool, n=1, cutoff=0.6)
        return f"did you mean '{matches[0]}'?" if matches else None

    def _around(self, ordered: list[str], key: str) -> list[str]:
        i = bisect.bisect_left(ordered, key)
        k = self.NEIGHBOURS
        return ordered[max(0, i - k) : i + k]
