"""Jinja for the text targets: one environment, and filters that write literals safely.

Everything a PCG file supplies (names, labels, descriptions, numbers) reaches generated Python
only through `py`, which is `repr` for strings (quotes and backslashes escaped, so a label can
never end the string and become code) and canonical text for numbers; it reaches USD only through
`usd`, which escapes a USD string literal the same way.
"""

from __future__ import annotations

import functools
import math
import pathlib
from typing import Any

import jinja2

TEMPLATES = pathlib.Path(__file__).resolve().parent.parent / "templates"


def py(value: Any) -> str:
    if value is None or isinstance(value, bool):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return f"float({str(value)!r})"
        return repr(value)
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, list):
        return "[" + ", ".join(py(v) for v in value) + "]"
    if isinstance(value, tuple):
        inner = ", ".join(py(v) for v in value)
        return f"({inner},)" if len(value) == 1 else f"({inner})"
    raise TypeError(f"no Python literal for {value!r}")


def usd_string(s: str) -> str:
    """A USD string literal: every character that could end it or break the line is escaped."""
    escaped = s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\r", "\\r")
    return f'"{escaped}"'


@functools.cache
def environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES)),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
        autoescape=False,  # Python, not HTML: values go through the `py` filter instead
    )
    env.filters["py"] = py
    env.filters["usd"] = usd_string
    return env


def render(template: str, **context: Any) -> str:
    return environment().get_template(template).render(**context)
