"""Jinja for the text targets: one environment, and filters that write text safely.

Everything a PCG file or its name supplies (file names, names, labels, descriptions, numbers)
reaches a generated file only through a filter that escapes it for its place:
- `py`: a Python literal (`repr` for strings: quotes, backslashes and every unprintable character
  escaped, so a label can never end the string and become code);
- `usd`: a USD string literal, escaped the same way in USD's syntax;
- `comment`: text inside a comment of any target (Python `#`, OpenSCAD `//` and `/* */`, USD `#`),
  on one line that nothing can end early;
- `ident`: an identifier, checked to be one;
- `code`: text an emitter has already built from the above (statements, expressions), marked
  `Code` where it was built.
The environment's `finalize` refuses any value that is not `Code`, so a template that interpolates
a raw string (`{{ x }}` with no filter) fails on its first render instead of writing it out.
"""

from __future__ import annotations

import functools
import pathlib
import re
from collections.abc import Iterable, Sequence
from typing import Any

import jinja2

from proc3d import literals
from proc3d.ir.core import Program

TEMPLATES = pathlib.Path(__file__).resolve().parent.parent / "templates"


def generated_by(program: Program) -> str:
    """Where a generated file came from, as every text target's header says it: "pcgc VERSION from
    FILE" (raw text: each target puts it through its own escaping)."""
    from proc3d import __version__

    source = pathlib.PurePath(program.source.filename).name if program.source else "<input>"
    return f"pcgc {__version__} from {source}"


class Code(str):
    """Text already valid where a template puts it: escaped literals, checked identifiers, and
    statements an emitter built from them. Only Code may reach a template's output."""

    __slots__ = ()


def py(value: Any) -> Code:
    return Code(literals.python(value))


def _unprintable(ch: str) -> bool:
    # str.isprintable is False for controls (NUL, \t, \n, \v, \f, \r, \x1c-\x1f, \x7f, \x85),
    # the line and paragraph separators \u2028 and \u2029, format characters (bidi overrides),
    # unassigned code points and lone surrogates (undecodable bytes of a file name).
    return not ch.isprintable()


def usd_string(s: str) -> Code:
    """A USD string literal. Quotes and backslashes are escaped; every unprintable character is
    written as `\\xHH` escapes of its UTF-8 bytes, which is how Sdf's text format reads them (a lone
    surrogate, which has no UTF-8, as the text of its Python escape)."""
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif "\ud800" <= ch <= "\udfff":
            out.append(f"\\\\u{ord(ch):04x}")
        elif _unprintable(ch):
            out.append("".join(f"\\x{b:02x}" for b in ch.encode("utf-8")))
        else:
            out.append(ch)
    return Code('"' + "".join(out) + '"')


def comment(text: object) -> Code:
    """Text for inside a comment, in any target: one line that cannot end the comment early.

    A backslash is doubled, every unprintable character is written as its Python escape (`\\n`,
    `\\r`, `\\x85`, `\\u2028`…: Python ends a `#` comment at a lone \\r too, and other readers at
    \\u2028), and `*/` (the end of an OpenSCAD block comment) as `*\\/`."""
    out = []
    for ch in str(text):
        if ch == "\\":
            out.append("\\\\")
        elif _unprintable(ch):
            out.append(ch.encode("unicode_escape", "backslashreplace").decode("ascii"))
        else:
            out.append(ch)
    return Code("".join(out).replace("*/", "*\\/"))


def unique_names(wanted: Sequence[str], reserved: Iterable[str] = ()) -> list[str]:
    """Names unique by construction, one per wanted name, for targets that need them so (USD's
    sibling prims, Infinigen's group sockets): the first to want a name has it, unless it is
    reserved; any other gets the first `name_N` that nothing wants, reserves or was given."""
    taken = set(wanted) | set(reserved)
    given = set(reserved)
    out = []
    for name in wanted:
        if name in given:
            n = 1
            while f"{name}_{n}" in taken:
                n += 1
            name = f"{name}_{n}"
            taken.add(name)
        given.add(name)
        out.append(name)
    return out


_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def ident(name: object) -> Code:
    """An identifier of every target (ASCII letters, digits, `_`), checked: anything else raises."""
    if not isinstance(name, str) or not _IDENT.fullmatch(name):
        raise ValueError(f"not an identifier: {name!r}")
    return Code(name)


def code(text: object) -> Code:
    """Text an emitter built and marked as Code; anything else raises (it was never escaped)."""
    if not isinstance(text, Code):
        raise TypeError(f"unescaped text reached a template: {text!r}")
    return text


def _finalize(value: object) -> Code:
    if isinstance(value, Code):
        return value
    raise TypeError(f"a template interpolated {value!r} without a filter (py, usd, comment, ident or code)")


FILTERS = {"py": py, "usd": usd_string, "comment": comment, "ident": ident, "code": code}


@functools.cache
def environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES)),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
        autoescape=False,  # not HTML: every value goes through one of FILTERS, and _finalize checks
        finalize=_finalize,
    )
    env.filters.update(FILTERS)
    return env


def render(template: str, **context: Any) -> str:
    return environment().get_template(template).render(**context)
