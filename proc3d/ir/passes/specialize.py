"""Pass `specialize`: binds parameters to values.

`bake=True` turns every parameter into a constant (given value or default), giving the constant
program a baked target (glTF, STL) needs. `bake=False` keeps the parameters exposed and only moves
their defaults, which is what `--set` means for a parametric target (Blender, OpenSCAD).
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Mapping
from dataclasses import replace

from proc3d.diagnostics import Diagnostics, Span, did_you_mean
from proc3d.ir.build import retyped
from proc3d.ir.core import Op, ParamSpec, Program, Value, const, format_value, param
from proc3d.ir.rewrite import Pat, Rule, graph_rewrite
from proc3d.ir.safe_math import INT_MAX, INT_MIN, describe, representable
from proc3d.ir.types import BOOL, FLOAT, INT, VECTOR

NAME = "specialize"
# ASCII only: `\d` would take full-width and other Unicode digits, which int() and float() read.
_NUM = re.compile(r"[-+]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][-+]?[0-9]+)?", re.ASCII)
_INT = re.compile(r"[-+]?[0-9]+", re.ASCII)
_BRACKETS = {"(": ")", "[": "]"}


def parse_value(text: str, spec: ParamSpec) -> Value | None:
    """A `--set` value as the parameter's type, or None if it does not read as one."""
    s = text.strip()
    if spec.type == BOOL:
        return {"true": True, "false": False, "1": True, "0": False}.get(s.lower())
    if spec.type == INT:
        return int(s) if _INT.fullmatch(s) and len(s) <= 12 else None  # 12 digits: past every int32
    if spec.type == FLOAT:
        return float(s) if _NUM.fullmatch(s) else None
    if s[:1] in _BRACKETS:
        if s[-1:] != _BRACKETS[s[0]]:
            return None  # unbalanced: (1, 2, 3]  or  (1, 2, 3
        s = s[1:-1]
    parts = [p.strip() for p in s.split(",")]
    if len(parts) == 3 and all(_NUM.fullmatch(p) for p in parts):
        return (float(parts[0]), float(parts[1]), float(parts[2]))
    return None


def check_values(program: Program, values: Mapping[str, object], diags: Diagnostics) -> dict[str, Value]:
    """Validate overrides (strings from a command line, or Python values) against the parameters."""
    out: dict[str, Value] = {}
    for name, raw in values.items():
        spec = program.param(name)
        if spec is None:
            hint = did_you_mean(name, [p.name for p in program.params])
            known = ", ".join(p.name for p in program.params) or "none"
            diags.error("PCG050", f"unknown parameter '{name}'", None, hint or f"parameters: {known}")
            continue
        value = _coerce(raw, spec)
        if value is None:
            diags.error(
                "PCG051",
                f"'{_shown(raw)}' is not a valid {spec.type} for parameter '{name}'",
                _span(spec),
                _example(spec),
            )
            continue
        if not representable(value, spec.type.name):
            # NaN passes every comparison with a range, so finiteness is checked first, apart.
            limit = f"from {INT_MIN} to {INT_MAX}" if spec.type == INT else "finite, at most about 3.4e38 in size"
            diags.error(
                "PCG051",
                f"{name}={describe(value)} cannot be held by Blender's 32-bit {spec.type} sockets",
                _span(spec),
                f"a {spec.type} value is {limit}",
            )
            continue
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if number and _outside(value, spec):
            diags.error(
                "PCG052",
                f"{name}={format_value(value)} is outside its range [{spec.min}, {spec.max}]",
                _span(spec),
                f"choose a value from {spec.min} to {spec.max}",
            )
            continue
        out[name] = value
    return out


def _outside(value: object, spec: ParamSpec) -> bool:
    assert isinstance(value, int | float)
    return (spec.min is not None and value < spec.min) or (spec.max is not None and value > spec.max)


def _coerce(raw: object, spec: ParamSpec) -> Value | None:
    # From the API: Python or numpy numbers (numbers.Real / Integral), never a bool for a number.
    if isinstance(raw, str):
        return parse_value(raw, spec)
    if spec.type == BOOL:
        return bool(raw) if _is_bool(raw) else None
    if spec.type == INT:
        return int(raw) if isinstance(raw, numbers.Integral) and not _is_bool(raw) else None
    if spec.type == FLOAT:
        return _float(raw) if isinstance(raw, numbers.Real) and not _is_bool(raw) else None
    items = raw.tolist() if hasattr(raw, "tolist") else raw  # a numpy array of three
    if spec.type != VECTOR or not isinstance(items, tuple | list) or len(items) != 3:
        return None
    if not all(isinstance(c, numbers.Real) and not _is_bool(c) for c in items):
        return None
    return (_float(items[0]), _float(items[1]), _float(items[2]))


def _float(raw: numbers.Real) -> float:
    """float(), except that an int too big for a float is infinite (and so refused as unholdable)."""
    try:
        return float(raw)
    except OverflowError:
        if isinstance(raw, int):
            return math.inf if raw > 0 else -math.inf
        raise


def _is_bool(raw: object) -> bool:
    return isinstance(raw, bool) or type(raw).__name__ == "bool_"  # numpy's bool is not a bool


def _shown(raw: object) -> str:
    if isinstance(raw, int) and raw.bit_length() > 128:  # str() of a huge int is slow, or refused
        return f"an integer of {raw.bit_length()} bits"
    text = str(raw)
    return text if len(text) <= 40 else text[:37] + "..."


def _span(spec: ParamSpec) -> Span | None:
    return spec.span


def _example(spec: ParamSpec) -> str:
    return {
        "float": f"write a number, e.g. {spec.name}=1.5",
        "int": f"write a whole number, e.g. {spec.name}=3",
        "bool": f"write true or false, e.g. {spec.name}=true",
        "vector": f"write three numbers, e.g. {spec.name}=1,0,2",
    }[spec.type.name]


def run(program: Program, values: Mapping[str, Value], bake: bool = True) -> Program:
    """Bind checked values (see `check_values`). With bake, every parameter becomes a constant."""
    if not bake:
        params = tuple(replace(p, default=values[p.name]) if p.name in values else p for p in program.params)
        moved = tuple((p, values[p.name]) for p in program.params if p.name in values)
        return program.with_(params=params, baked=program.baked + moved)
    binding = {p.name: const(values.get(p.name, p.default), p.type) for p in program.params}

    def bind(op: Op) -> Op | None:
        return binding.get(str(op.attr("name")))

    prog = graph_rewrite(program, (Rule("bind-param", Pat("param", name="op"), bind),), retype=retyped)
    baked = tuple((p, values.get(p.name, p.default)) for p in program.params)
    return prog.with_(params=(), baked=program.baked + baked)


__all__ = ["NAME", "check_values", "param", "parse_value", "run"]
