"""Pass `fold`: constant folding and algebraic simplification, as a table of rewrite rules.

Every node with a `fold` function in the node table folds when all its operands are constants
(the values agree with Blender's safe math, `proc3d.ir.compute`); a result no Blender socket holds
(inf, an int past 32 bits) is an error at its node (PCG034). The other rules are identities that
hold for every input: those about one node come from the `traits` of its table entry (an identity
element, an absorbing one, an involution, inputs that make an empty result); the ones written here
relate two nodes (`(v.x, v.y, v.z)` is `v`) or are about how the lowering spells something.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

from proc3d.diagnostics import Diagnostics
from proc3d.ir.build import node, retyped
from proc3d.ir.compute import UnrepresentableError, compute, diagnostic, operand_kinds
from proc3d.ir.core import Op, Program, const, empty
from proc3d.ir.rewrite import Pat, Rule, cst, graph_rewrite, var
from proc3d.ir.schema import EMPTY_GEOMETRY, NodeDef, Traits
from proc3d.ir.table import NODES, ONE3, ZERO3
from proc3d.ir.types import FLOAT, INT, GeometryType, ScalarType, single

NAME = "fold"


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


def _one_value(op: Op) -> ScalarType:
    # The constant a field folds to is one value (a field of a constant is that constant).
    t = single(op.type)
    assert isinstance(t, ScalarType)
    return t


def _compose_scales(v: Op, a: Op, b: Op) -> Op:
    # Degrees turned to radians and back (align_rotation feeding a rotation input) cancel exactly.
    k = float(a.value) * float(b.value)  # type: ignore[arg-type]
    return v if k == 1.0 else node("vector.scale", [v, const(k)])


def _compose_translations(g: Op, t1: Op, t2: Op) -> Op:
    return node("transform", [g, node("vector.add", [t1, t2]), const(ZERO3), const(ONE3)])


# ── rules derived from the table's traits ─────────────────────────────────────────────────────


def _chosen(fn: Callable[..., Op | None], when: tuple[str, str | bool] | None) -> Callable[..., Op | None]:
    if when is None:
        return fn
    option, choice = when
    return lambda op, **caps: fn(op, **caps) if op.attr(option) == choice else None


def _operand(value: object) -> Pat:
    return Pat("empty") if value == EMPTY_GEOMETRY else cst(value)


def _two(nd: NodeDef, name: str, at: Pat) -> tuple[Pat, ...]:
    # The operand patterns of a two-input node with `at` in input `name` and `x` in the other.
    assert len(nd.inputs) == 2, f"{nd.name}: identity and absorbing traits are for two-input nodes"
    return tuple(at if i.name == name else var("x") for i in nd.inputs)


def _empty_inputs(inputs: tuple[int, ...]) -> Callable[..., Op | None]:
    # Typed by their input, these ops must not keep a stale geometry type once it folded to empty.
    return lambda op: empty() if any(op.operands[i].name == "empty" for i in inputs) else None


def _rules_of(nd: NodeDef, t: Traits) -> Iterator[tuple[str, Rule]]:
    """(stage, rule) for each fact of `t`; value facts come before the hand-written geometry rules,
    empty inputs last, as they were written before they were derived."""
    tag = nd.name + (f"[{t.when[1]}]" if t.when else "")
    if t.identity is not None:
        name, value = t.identity
        pat = Pat(nd.name, _two(nd, name, _operand(value)), name="op", commutative=t.commutative)
        yield "value", Rule(f"{tag}-identity", pat, _chosen(lambda op, x: _same_type(x, op), t.when))
    if t.absorbs is not None:
        name, value, result = t.absorbs
        pat = Pat(nd.name, _two(nd, name, cst(value)), name="op", commutative=t.commutative)
        yield "value", Rule(f"{tag}-absorbs", pat, _chosen(lambda op, x, r=result: const(r, _one_value(op)), t.when))
    if t.involution:
        inner = Pat(nd.name, (Pat(nd.name, (var("x"),)),), name="op")
        yield "value", Rule(f"{tag}-involution", inner, _chosen(lambda op, x: x, t.when))
    if t.identity_at_defaults:
        rest = tuple(_operand(i.default) for i in nd.inputs[1:])
        pat = Pat(nd.name, (var("x"), *rest), name="op")
        yield "geometry", Rule(f"{tag}-identity", pat, _chosen(lambda op, x: x, t.when))
    if t.empty_if:
        where = tuple(i for i, inp in enumerate(nd.inputs) if inp.name in t.empty_if)
        assert len(where) == len(t.empty_if), f"{nd.name}: empty_if names an input it does not have"
        yield "empty", Rule(f"{tag}-empty-input", Pat(nd.name, name="op"), _chosen(_empty_inputs(where), t.when))


def _derived(stage: str) -> tuple[Rule, ...]:
    return tuple(rule for nd in NODES.values() for t in nd.traits for s, rule in _rules_of(nd, t) if s == stage)


# fmt: off
RULES: tuple[Rule, ...] = (
    Rule("const-fold",         Pat(name="op"), fold_constants),
    *_derived("value"),
    # how `-x` lowers
    Rule("double-negation",    Pat("math.multiply", (Pat("math.multiply", (var("x"), cst(-1))), cst(-1))), lambda x: x),
    Rule("separate-combine",   Pat("separate_xyz", (Pat("combine_xyz", (var("x"), var("y"), var("z"))),), name="op"),
                               lambda op, x, y, z: {"x": x, "y": y, "z": z}[op.attr("axis")]),
    Rule("scale-scale",        Pat("vector.scale", (Pat("vector.scale", (var("v"), cst(name="a"))), cst(name="b"))), _compose_scales),
    Rule("combine-separate",   Pat("combine_xyz", (Pat("separate_xyz", (var("v"),), name="a"),
                                                   Pat("separate_xyz", (var("v"),), name="b"),
                                                   Pat("separate_xyz", (var("v"),), name="c"))),
                               lambda v, a, b, c: v if (a.attr("axis"), b.attr("axis"), c.attr("axis")) == ("x", "y", "z") else None),
    # geometry
    Rule("switch-const",       Pat("switch", (cst(name="c"), var("t"), var("f")), name="op"), _pick_branch),
    Rule("switch-same",        Pat("switch", (var("c"), var("x"), var("x")), name="op"), lambda op, c, x: _same_type(x, op)),
    *_derived("geometry"),
    Rule("translate-translate", Pat("transform", (Pat("transform", (var("g"), var("t1"), cst(ZERO3), cst(ONE3))),
                                                 var("t2"), cst(ZERO3), cst(ONE3))), _compose_translations),
    Rule("join-trivial",       Pat("join", name="op"), _join),
    Rule("realize-nothing",    Pat("realize", (var("g"),)), lambda g: g if isinstance(g.type, GeometryType) and not g.type.has("instances") else None),
    *_derived("empty"),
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
