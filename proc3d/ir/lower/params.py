"""Parameters: an `in` statement becomes a slider or a toggle (its type, default, range and label),
and an int slider that only feeds floats is worth a warning."""

from __future__ import annotations

from collections.abc import Sequence

from proc3d.diagnostics import Diagnostics
from proc3d.ir import table
from proc3d.ir.core import Op, ParamSpec, const, toposort
from proc3d.ir.lower.literals import literal
from proc3d.ir.lower.names import Scope
from proc3d.ir.types import FLOAT, INT, ScalarType
from proc3d.lang import ast


def param_spec(diags: Diagnostics, stmt: ast.Param) -> ParamSpec | None:
    """What the statement declares, or None (reported) when its default or range is wrong."""
    reported = len(diags.items)
    default = literal(diags, stmt.default)
    if default is None and len(diags.items) > reported:
        return None  # a number no socket can hold (PCG026), already reported
    if default is None:
        diags.error(
            "PCG033",
            f"the default of parameter '{stmt.name}' must be a literal",
            stmt.default.span,
            "write a number, true/false or (x, y, z); compute derived values in a node line",
        )
        return None
    t = const(default).type
    assert isinstance(t, ScalarType)
    lo = hi = None
    if stmt.range is not None:
        lo_e, hi_e = stmt.range
        lo, hi = literal(diags, lo_e), literal(diags, hi_e)
        span = lo_e.span.merge(hi_e.span)
        if len(diags.items) > reported:
            return None
        if t not in (FLOAT, INT):
            diags.error(
                "PCG031",
                f"a {t} parameter cannot have a range",
                span,
                "only int and float parameters take [min, max]",
            )
            return None
        if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in (lo, hi)):
            diags.error("PCG031", "range bounds must be number literals", span, "write [min, max]")
            return None
        assert isinstance(lo, int | float) and isinstance(hi, int | float)
        if t == INT and not (isinstance(lo, int) and isinstance(hi, int)):
            diags.error(
                "PCG031",
                f"the range of int parameter '{stmt.name}' must be whole numbers",
                span,
                "write the bounds without a decimal point, or make the default a float",
            )
            return None
        if lo > hi:
            diags.error(
                "PCG031",
                f"range [{lo}, {hi}] is empty: min is above max",
                span,
                f"did you mean [{hi}, {lo}]?",
            )
            return None
        assert isinstance(default, int | float)
        if not lo <= default <= hi:
            diags.error(
                "PCG030",
                f"default {default} of '{stmt.name}' is outside its range [{lo}, {hi}]",
                stmt.default.span,
                "move the default into the range, or widen the range",
            )
            return None
        if t == FLOAT:
            lo, hi = float(lo), float(hi)
    assert lo is None or isinstance(lo, int | float)
    assert hi is None or isinstance(hi, int | float)
    return ParamSpec(
        stmt.name,
        t,
        const(default).value,
        lo,
        hi,
        stmt.label.value if stmt.label else "",
        stmt.description.value if stmt.description else None,
        stmt.group,
        span=stmt.span,
    )


def warn_int_sliders(diags: Diagnostics, params: Sequence[ParamSpec], scope: Scope, out: Op) -> None:
    # `in x = 1 [0, 2]` is an int, so its slider moves in steps of 1. That is right for a count,
    # and a surprise when every use takes a float anyway: warn then (PCG105), and only then.
    users: dict[Op, list[tuple[Op, int]]] = {}
    for op in toposort([out]):
        for k, o in enumerate(op.operands):
            users.setdefault(o, []).append((op, k))
    for spec in params:
        value = scope.env.get(spec.name)
        if spec.type != INT or spec.min is None or value is None or value not in users:
            continue  # a float, a bool, no range, or unused (PCG100 says so)
        if not _needs_int(value, users):
            diags.warning(
                "PCG105",
                f"int parameter '{spec.name}' only feeds float inputs, so its slider moves in whole steps",
                scope.defined_at[spec.name],
                f"for a continuous slider write the default with a decimal point: "
                f"in {spec.name} = {spec.default}.0 [{spec.min}, {spec.max}]",
            )


def _needs_int(value: Op, users: dict[Op, list[tuple[Op, int]]]) -> bool:
    """Whether an int value reaches an input declared int (a count), directly or through int
    results (n + 1, switch(c, n, 2)); a float input or a comparison takes any number."""
    stack, seen = [value], {value}
    while stack:
        v = stack.pop()
        for user, k in users.get(v, ()):
            nd = table.NODES[user.name]
            declared = nd.inputs[0] if nd.variadic else nd.inputs[k]
            if declared.type == INT:
                return True
            if user.type == INT and user not in seen:
                seen.add(user)
                stack.append(user)
    return False
