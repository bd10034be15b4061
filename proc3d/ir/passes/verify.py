"""Pass `verify`: checks the IR against the node table — names, arity, types, options and ranges.

Lowering already type-checks what a user writes; verify guards everything else that makes IR (the IR
text parser, later passes, extraction, LLM output) and reports constants outside an input's range.
"""

from __future__ import annotations

from collections.abc import Mapping

from proc3d import literals
from proc3d.diagnostics import Diagnostics, Source, Span, merged
from proc3d.ir.build import misplaced_fields, result_type
from proc3d.ir.core import Op, ParamSpec, Program, format_value
from proc3d.ir.ranges import EFFECT
from proc3d.ir.table import NODES
from proc3d.ir.types import FLOAT, INT, VECTOR, GeometryType, assignable, single

NAME = "verify"


def check(program: Program, check_ranges: bool = True) -> Diagnostics:
    diags = Diagnostics(program.source)
    params = {p.name: p for p in program.params}
    for p in program.params:
        bounded = p.min is not None and p.max is not None and isinstance(p.default, int | float)
        if bounded and not p.min <= p.default <= p.max:  # type: ignore[operator]
            diags.error(
                "PCG030",
                f"default {format_value(p.default)} of '{p.name}' is outside its range [{p.min}, {p.max}]",
                p.span,
                "move the default into the range, or widen the range",
            )
    for op in program.body:
        _check_op(op, program, params, diags, check_ranges)
    if not any(op is program.output for op in program.body):
        diags.error("PCG061", "the output is not defined in the program body", None, None)
    return diags


_IR_HINT = "docs/nodes.md lists every op's inputs, options and result; `pcgc ir` prints valid IR"


class _IRDiagnostics:
    """Adds the same hint to every PCG061, so each check below stays one line."""

    def __init__(self, diags: Diagnostics) -> None:
        self.diags = diags

    def error(self, code: str, message: str, span: Span | None, hint: str | None) -> None:
        self.diags.error(code, message, span, hint or (_IR_HINT if code == "PCG061" else None))


def _check_op(
    op: Op, program: Program, params: Mapping[str, ParamSpec], raw: Diagnostics, check_ranges: bool = True
) -> None:
    diags = _IRDiagnostics(raw)
    span: Span | None = program.spans.get(op)
    if op.name == "const":
        return
    if op.name == "empty":
        return
    if op.name == "param":
        spec = program.param(str(op.attr("name")))
        if spec is None:
            diags.error("PCG061", f"param @{op.attr('name')} is not declared", span, "declare it with `param @name …`")
        elif spec.type != op.type:
            diags.error("PCG061", f"param @{spec.name} is {spec.type}, used as {op.type}", span, None)
        return
    nd = NODES.get(op.name)
    if nd is None:
        diags.error("PCG061", f"unknown op '{op.name}'", span, None)
        return
    if not nd.variadic and len(op.operands) != len(nd.inputs):
        diags.error("PCG061", f"{op.name} takes {len(nd.inputs)} operands, got {len(op.operands)}", span, None)
        return
    for opt in nd.options:
        if op.attr(opt.name) not in opt.choices:
            diags.error("PCG061", f"{op.name}: option {opt.name}={op.attr(opt.name)!r} is not a choice", span, None)
            return
    inputs = [nd.inputs[0]] * len(op.operands) if nd.variadic else list(nd.inputs)
    for inp, operand in zip(inputs, op.operands, strict=True):
        # Geometry of another kind is valid IR: Blender passes it by (fill of a mesh is empty). Source
        # that can only be wrong was refused in lowering (PCG021); a switch folded by specialize may
        # legitimately leave, say, fill(mesh).
        if isinstance(inp.type, GeometryType) and isinstance(operand.type, GeometryType):
            continue
        if not assignable(single(operand.type), inp.type):
            diags.error(
                "PCG061",
                f"{op.name}: operand '{inp.name}' expects {inp.type}, got {operand.type}",
                span,
                None,
            )
            return
        if operand.name == "param" and inp.type in (FLOAT, INT):
            spec = program.param(str(operand.attr("name")))
            if spec is not None and spec.min is not None and spec.max is not None:
                low = inp.min is not None and spec.min < inp.min
                high = inp.max is not None and spec.max > inp.max
                if low or high:
                    bound = spec.min if low else spec.max
                    limit = inp.min if low else inp.max
                    effect = "past it " + EFFECT[inp.below if low else inp.above]
                    raw.warning(
                        "PCG103",
                        f"parameter '{spec.name}' can be {format_value(bound)}, "
                        f"but {nd.overload or nd.name}.{inp.name} "
                        f"is {'at least' if low else 'at most'} {_b(limit)} ({effect})",
                        spec.span,
                        f"narrow the range of '{spec.name}' to fit [{_b(inp.min)}, {_b(inp.max)}]",
                    )
        if check_ranges and operand.is_const and inp.type in (FLOAT, INT, VECTOR):
            v = operand.value
            worst = _outside(v, inp.min, inp.max)
            if worst is not None:
                shown = literals.message(worst)  # what Blender would hold (float32), to 6 digits
                diags.error(
                    "PCG032",
                    f"{nd.overload or nd.name}: {inp.name}={shown} is outside [{_b(inp.min)}, {_b(inp.max)}]",
                    span,
                    f"use a value in the range{f'; the minimum is {_b(inp.min)}' if inp.min is not None else ''}",
                )
    for i in misplaced_fields(nd, [o.type for o in op.operands], dict(op.attrs)):
        name = (nd.inputs[0] if nd.variadic else nd.inputs[i]).name
        diags.error("PCG061", f"{op.name}: operand '{name}' needs one value, got {op.operands[i].type}", span, None)
        return
    want = result_type(nd, [o.type for o in op.operands], dict(op.attrs))
    if isinstance(want, str):
        diags.error("PCG061", f"{op.name}: {want}", span, None)
    elif want != op.type:
        diags.error("PCG061", f"{op.name} gives {want}, but the IR says {op.type}", span, None)


def _outside(v: object, lo: float | None, hi: float | None) -> float | None:
    """The first value (or vector component) outside [lo, hi], or None."""
    for x in v if isinstance(v, tuple) else (v,):
        assert isinstance(x, int | float)
        if (lo is not None and x < lo) or (hi is not None and x > hi):
            return float(x) if isinstance(v, tuple) else x
    return None


def _b(v: float | None) -> str:
    return "…" if v is None else format_value(v)


def run(program: Program, check_ranges: bool = True) -> Program:
    """`check_ranges=False` after the `ranges` pass: what is still outside a range there is a value
    Blender computes with (a negative radius), derived from a parameter, not a literal."""
    diags = check(program, check_ranges)
    diags.raise_if_errors()
    warnings = merged(program.warnings, diags.warnings)
    return program.with_(warnings=warnings) if len(warnings) > len(program.warnings) else program


__all__ = ["NAME", "Source", "check", "run"]
