"""Values written as literals: one function per syntax that reads them, on one float formatting.

A float is written as the shortest text that reads back to the same double (`shortest`), in every
syntax but a message, which shows it to 6 significant digits. The syntaxes differ in the rest:
- `pcg`: PCG source and IR text (`true`, `3`, `0.5`, `(1.0, 2.0, 3.0)`);
- `openscad`: OpenSCAD (`[1, 2, 3]`; an integral float without its `.0`);
- `usd`: USD's text format (`(1.0, 2.0, 3.0)`, every component a double);
- `python`: Python source in generated scripts (`float('inf')`, strings, lists and tuples too);
- `message`: a number inside a diagnostic's text (`0.1`, not `0.10000000149011612`).

Nothing here imports the rest of the package, so any layer may use it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from proc3d.ir.core import Value


def shortest(v: float) -> str:
    """The shortest text that reads back to the same double (Python's repr of a float)."""
    return repr(float(v))


def _bool(v: bool) -> str:
    return "true" if v else "false"


def pcg(value: Value) -> str:
    """Canonical text of a value: the shortest repr that reads back exactly."""
    if isinstance(value, bool):
        return _bool(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return shortest(value)
    return "(" + ", ".join(pcg(v) for v in value) + ")"


def openscad(value: Value) -> str:
    """An OpenSCAD literal. An integral float is written as an integer (`-0.0` as `0`), as a
    person would write it; OpenSCAD has one number type."""
    if isinstance(value, tuple):
        return "[" + ", ".join(openscad(c) for c in value) + "]"
    if isinstance(value, bool):
        return _bool(value)
    if isinstance(value, int):
        return str(value)
    if value == int(value) and abs(value) < 1e15:
        return str(int(value)) if value != 0 or math.copysign(1, value) > 0 else "0"
    return shortest(value)


def usd(value: Value) -> str:
    """A USD literal: a tuple is a double3, each component a double."""
    if isinstance(value, bool):
        return _bool(value)
    if isinstance(value, tuple):
        return "(" + ", ".join(shortest(c) for c in value) + ")"
    if isinstance(value, int):
        return str(value)
    return shortest(value)


def python(value: object) -> str:
    """A Python literal: `repr` for strings (quotes, backslashes and every unprintable character
    escaped), `float('inf')` for a float that has no literal."""
    if value is None or isinstance(value, bool):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return f"float({str(value)!r})"
        return shortest(value)
    if isinstance(value, str):
        return repr(str(value))
    if isinstance(value, list):
        return "[" + ", ".join(python(v) for v in value) + "]"
    if isinstance(value, tuple):
        inner = ", ".join(python(v) for v in value)
        return f"({inner},)" if len(value) == 1 else f"({inner})"
    raise TypeError(f"no Python literal for {value!r}")


def message(value: object) -> str:
    """A value inside a diagnostic's text: a float to 6 significant digits, what Blender's float32
    holds (-0.1, not -0.10000000894069672)."""
    if isinstance(value, tuple):
        return "(" + ", ".join(message(c) for c in value) + ")"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)
