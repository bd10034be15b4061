"""Jinja for the text targets: one environment, and a `py` filter that writes Python literals.

Everything a PCG file supplies (names, labels, descriptions, numbers) reaches generated Python
only through `py`, which is `repr` for strings (quotes and backslashes escaped, so a label can
never end the string and become code) and canonical text for numbers.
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
    from proc3d.backends.usd import usd_string

    env.filters["usd"] = usd_string
    return env


def render(template: str, **context: Any) -> str:
    return environment().get_template(template).render(**context)
