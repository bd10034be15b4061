"""Computing one value node, as Blender computes it: the one place folding and the evaluator share.

The operands are taken as the node's input sockets hold them (an int given to a float input is a
float32, as Blender converts it), the node table's `fold` runs, and the result must be a value a
Blender socket holds: a finite float32, a 32-bit int. Anything else (exp(1000), 3 ** 2147483648, an
int sum past 2**31) is refused with `UnrepresentableError`, which names the node: the diagnostic
(PCG034) then points at the line that made it, in `pcgc check`, in a baked target and in a live edit
alike. Because every literal, every parameter value and every result is checked, no computation ever
sees infinity, NaN or an unbounded integer.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from proc3d.diagnostics import Diagnostic, Source, Span
from proc3d.ir import safe_math as sm
from proc3d.ir.core import Value
from proc3d.ir.schema import NodeDef
from proc3d.ir.types import FLOAT, INT, ScalarType, Type, single

CODE = "PCG034"


class UnrepresentableError(Exception):
    """A node's result that no Blender socket holds. `value` is None when the math is undefined."""

    def __init__(self, node: NodeDef, value: object) -> None:
        super().__init__(node.name, value)
        self.node = node
        self.value = value


def operand_kinds(node: NodeDef, operand_types: Sequence[Type]) -> list[str]:
    """The socket kind each operand is held as: its input's type, except that int-closed math on
    ints stays in ints (abs(-3), a count plus one)."""
    if node.int_closed and all(single(t) == INT for t in operand_types):
        return ["int"] * len(operand_types)
    return [str(i.type) for i in node.inputs]


def compute(
    node: NodeDef,
    result: ScalarType,
    kinds: Sequence[str | None],
    operands: Sequence[Value],
    options: Sequence[object],
) -> Value:
    """The value of `node` on `operands` (held as `kinds`; None: already held so), or
    UnrepresentableError."""
    args = [v if k is None else _held(v, k) for v, k in zip(operands, kinds, strict=True)]
    assert node.fold is not None, node.name
    try:
        value = node.fold(*args, *options)
    except (ArithmeticError, ValueError):  # math.exp(1000) raises OverflowError
        raise UnrepresentableError(node, None) from None
    # The common cases, kept short (a live edit computes every dependent op): a float or a vector
    # of floats, rounded to float32, where beyond float32's range is inf.
    kind = result.name
    if kind == "float" and type(value) is float:
        f = sm.f32(value)
        if math.isfinite(f):
            return f
        raise UnrepresentableError(node, value)
    if kind == "vector" and type(value) is tuple:
        v = sm.f32x3(value)
        if math.isfinite(v[0]) and math.isfinite(v[1]) and math.isfinite(v[2]):
            return v
        raise UnrepresentableError(node, value)
    if result == INT and isinstance(value, float):
        if not value.is_integer():
            raise UnrepresentableError(node, value)
        value = int(value)
    if result == FLOAT and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    held = _held(value, str(result))
    if not sm.representable(held, str(result)):
        raise UnrepresentableError(node, value)
    return held


def _held(v: Value, kind: str) -> Value:
    if kind == "float" and isinstance(v, int | float) and not isinstance(v, bool):
        return sm.f32(float(v))
    if kind == "vector" and isinstance(v, tuple):
        return sm.f32x3(v)
    return v


def diagnostic(err: UnrepresentableError, span: Span | None, source: Source | None = None) -> Diagnostic:
    name = err.node.overload or err.node.name
    if err.value is None:
        what = f"{name} gives a result too large for Blender's 32-bit floats"
    elif isinstance(err.value, int) and not isinstance(err.value, bool):
        what = f"{name} gives {sm.describe(err.value)}, outside the 32-bit range of Blender's ints"
    else:
        what = f"{name} gives {sm.describe(err.value)}, which Blender's 32-bit floats cannot hold"
    return Diagnostic(
        CODE,
        what,
        span,
        "keep its inputs smaller (Blender's floats end at about 3.4e38, its ints at 2147483647); "
        "if they come from parameters, narrow their ranges",
    )
