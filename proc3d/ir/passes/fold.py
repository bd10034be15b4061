"""Pass `fold`: constant folding and algebraic simplification, as a table of rewrite rules.

Every node with a `fold` function in the node table folds when all its operands are constants
(the values agree with Blender's safe math, `proc3d.ir.compute`); a result no Blender socket holds
(inf, an int past 32 bits) is an error at its node (PCG034). The other rules are identities that
hold for every input, one per line.
"""

from __future__ import annotations

from proc3d.diagnostics import Diagnostics
from proc3d.ir.build import node, retyped
from proc3d.ir.compute import UnrepresentableError, compute, diagnostic, operand_kinds
from proc3d.ir.core import Op, Program, const, empty
from proc3d.ir.rewrite import Pat, Rule, cst, graph_rewrite, var
from proc3d.ir.table import NODES
from proc3d.ir.types import FLOAT, INT, GeometryType, ScalarType

NAME = "fold"
ZERO3, ONE3 = (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)


def fold_constants(op: Op) -> Op | None:
    nd = NODES.get(op.name)
    if nd is None or nd.fold is None or not op.operands or not all(o.is_const for o in op.operands):
        return None
    # Blender holds every number in float32: fold what it would compute, operands and result
    # rounded alike (or ceil(2.7 / 0.18) would fold to 16 where Blender makes 15).
    assert isinstance(op.type, ScalarType)
    kinds = operand_kinds(nd, [o.type for o in op.operands])
    try:
        value = compute(nd, op.type, kinds, [o.value for o in op.operands], [op.attr(o.name) for o in nd.options])
    except UnrepresentableError:
        return None  # left as it is: `run` reports it where it is still live
    return const(value, op.type)


def _same_type(x: Op, like: Op) -> Op | None:
    # An identity may only drop an op when the survivor has the op's own type (int + 0.0 is a float).
    return x if x.type == like.type else None


def _pick_branch(op: Op, c: Op, t: Op, f: Op) -> Op | None:
    chosen = t if c.value else f
    if chosen.is_const and chosen.type == INT and op.type == FLOAT:
        return const(float(chosen.value))  # type: ignore[arg-type]
    return chosen if chosen.type == op.type or isinstance(op.type, GeometryType) else None


def _join(op: Op) -> Op | None:
    if not op.operands:
        return empty()
    parts = [o for o in op.operands if o.name != "empty"]
    if len(parts) == len(op.operands) and len(parts) != 1:
        return None
    if not parts:
        return empty()
    return parts[0] if len(parts) == 1 else node("join", parts)


# Nodes that make nothing from nothing: the geometry input (by position) that, when empty, empties them.
_EMPTY_IN = {
    "transform": (0,),
    "flip_faces": (0,),
    "realize": (0,),
    "instance": (0, 1),
    "extrude": (0,),
    "fillet": (0,),
    "fill": (0,),
    "curve_to_mesh": (0,),
    "mirror": (0,),
    "array": (0,),
}


def _empty_in(op: Op) -> Op | None:
    # Typed by their input, these ops must not keep a stale geometry type once it folded to empty.
    where = _EMPTY_IN.get(op.name)
    if where and any(op.operands[i].name == "empty" for i in where):
        return empty()
    if op.name == "boolean" and op.operands[0].name == "empty":
        return op.operands[1] if op.attr("operation") == "union" else empty()
    if op.name == "boolean" and op.operands[1].name == "empty" and op.attr("operation") != "intersect":
        return op.operands[0]
    if op.name == "boolean" and op.operands[1].name == "empty":
        return empty()
    return None


def _compose_translations(g: Op, t1: Op, t2: Op) -> Op:
    return node("transform", [g, node("vector.add", [t1, t2]), const(ZERO3), const(ONE3)])


# fmt: off
RULES: tuple[Rule, ...] = (
    Rule("const-fold",         Pat(name="op"), fold_constants),
    # arithmetic identities
    Rule("add-zero",           Pat("math.add", (var("x"), cst(0)), name="op", commutative=True), lambda op, x: _same_type(x, op)),
    Rule("subtract-zero",      Pat("math.subtract", (var("x"), cst(0)), name="op"), lambda op, x: _same_type(x, op)),
    Rule("multiply-one",       Pat("math.multiply", (var("x"), cst(1)), name="op", commutative=True), lambda op, x: _same_type(x, op)),
    Rule("divide-one",         Pat("math.divide", (var("x"), cst(1)), name="op"), lambda op, x: _same_type(x, op)),
    Rule("power-one",          Pat("math.power", (var("x"), cst(1)), name="op"), lambda op, x: _same_type(x, op)),
    Rule("power-zero",         Pat("math.power", (var("x"), cst(0))), lambda x: const(1.0)),
    Rule("double-negation",    Pat("math.multiply", (Pat("math.multiply", (var("x"), cst(-1))), cst(-1))), lambda x: x),
    # vector identities
    Rule("vadd-zero",          Pat("vector.add", (var("v"), cst(ZERO3)), commutative=True), lambda v: v),
    Rule("vsubtract-zero",     Pat("vector.subtract", (var("v"), cst(ZERO3))), lambda v: v),
    Rule("vmultiply-one",      Pat("vector.multiply", (var("v"), cst(ONE3)), commutative=True), lambda v: v),
    Rule("vscale-one",         Pat("vector.scale", (var("v"), cst(1.0))), lambda v: v),
    Rule("separate-combine",   Pat("separate_xyz", (Pat("combine_xyz", (var("x"), var("y"), var("z"))),), name="op"),
                               lambda op, x, y, z: {"x": x, "y": y, "z": z}[op.attr("axis")]),
    Rule("combine-separate",   Pat("combine_xyz", (Pat("separate_xyz", (var("v"),), name="a"),
                                                   Pat("separate_xyz", (var("v"),), name="b"),
                                                   Pat("separate_xyz", (var("v"),), name="c"))),
                               lambda v, a, b, c: v if (a.attr("axis"), b.attr("axis"), c.attr("axis")) == ("x", "y", "z") else None),
    # logic
    Rule("not-not",            Pat("logic.not", (Pat("logic.not", (var("x"),)),)), lambda x: x),
    Rule("and-true",           Pat("logic.and", (var("x"), cst(True)), commutative=True), lambda x: x),
    Rule("and-false",          Pat("logic.and", (var("x"), cst(False, name="f")), commutative=True), lambda x, f: f),
    Rule("or-false",           Pat("logic.or", (var("x"), cst(False)), commutative=True), lambda x: x),
    Rule("or-true",            Pat("logic.or", (var("x"), cst(True, name="t")), commutative=True), lambda x, t: t),
    # geometry
    Rule("switch-const",       Pat("switch", (cst(name="c"), var("t"), var("f")), name="op"), _pick_branch),
    Rule("switch-same",        Pat("switch", (var("c"), var("x"), var("x")), name="op"), lambda op, c, x: _same_type(x, op)),
    Rule("transform-identity", Pat("transform", (var("g"), cst(ZERO3), cst(ZERO3), cst(ONE3))), lambda g: g),
    Rule("translate-translate", Pat("transform", (Pat("transform", (var("g"), var("t1"), cst(ZERO3), cst(ONE3))),
                                                 var("t2"), cst(ZERO3), cst(ONE3))), _compose_translations),
    Rule("join-trivial",       Pat("join", name="op"), _join),
    Rule("realize-nothing",    Pat("realize", (var("g"),)), lambda g: g if isinstance(g.type, GeometryType) and not g.type.has("instances") else None),
    Rule("flip-flip",          Pat("flip_faces", (Pat("flip_faces", (var("g"),)),)), lambda g: g),
    Rule("nothing-in",         Pat(name="op"), _empty_in),
)
# fmt: on


def run(program: Program, trace: list[str] | None = None) -> Program:
    folded = graph_rewrite(program, RULES, trace=trace, retype=retyped)
    _report_unrepresentable(folded)
    return folded


def _report_unrepresentable(program: Program) -> None:
    # A value node whose operands are all constants is still there only when its result is not a
    # value Blender holds (PCG034). Only live ops count: a branch a constant switch dropped does not.
    diags = Diagnostics(program.source)
    for op in program.live():
        nd = NODES.get(op.name)
        if nd is None or nd.fold is None or not op.operands or not all(o.is_const for o in op.operands):
            continue
        assert isinstance(op.type, ScalarType)
        kinds = operand_kinds(nd, [o.type for o in op.operands])
        try:
            compute(nd, op.type, kinds, [o.value for o in op.operands], [op.attr(o.name) for o in nd.options])
        except UnrepresentableError as err:
            diags.add(diagnostic(err, program.spans.get(op)))
    diags.raise_if_errors()
