"""The values of literals, checked against what Blender's sockets can hold (PCG026)."""

from __future__ import annotations

from proc3d.diagnostics import Diagnostics
from proc3d.ir import safe_math as sm
from proc3d.ir.core import Value
from proc3d.lang import ast


def number(diags: Diagnostics, e: ast.Number, negated: bool = False) -> int | float | None:
    """A number literal's value, or None (reported: PCG026) when no Blender socket can hold it.

    Ints are 32-bit and floats are 32-bit in Blender: a literal beyond that would be another
    number (or infinity) in every target, and big ints would make folding unbounded."""
    value = -e.value if negated else e.value
    text = ("-" if negated else "") + e.text
    if e.is_int and not (isinstance(value, int) and sm.INT_MIN <= value <= sm.INT_MAX):
        shown = text if len(text) <= 24 else f"{text[:12]}…({len(e.text)} digits)"
        diags.error(
            "PCG026",
            f"int {shown} is outside the 32-bit range of Blender's ints",
            e.span,
            f"ints go from {sm.INT_MIN} to {sm.INT_MAX}; write a float (such as 3e9) for a large number",
        )
        return None
    if not sm.representable(float(value), "float"):
        shown = text if len(text) <= 24 else f"{text[:12]}…({len(e.text)} characters)"
        diags.error(
            "PCG026",
            f"number {shown} is too large",
            e.span,
            "Blender holds numbers as 32-bit floats: at most about 3.4e38",
        )
        return None
    return value


def literal(diags: Diagnostics, e: ast.Expr) -> Value | None:
    """The value of a literal (number, bool, vector of numbers, negated number), else None."""
    if isinstance(e, ast.Number):
        return number(diags, e)
    if isinstance(e, ast.Bool):
        return e.value
    if isinstance(e, ast.UnaryOp) and e.op == "-" and isinstance(e.operand, ast.Number):
        return number(diags, e.operand, negated=True)
    if isinstance(e, ast.Vector):
        parts = [literal(diags, c) for c in (e.x, e.y, e.z)]
        if all(isinstance(p, int | float) and not isinstance(p, bool) for p in parts):
            return tuple(float(p) for p in parts)  # type: ignore[arg-type,return-value]
    return None
