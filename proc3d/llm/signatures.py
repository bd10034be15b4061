"""Call signatures for typed decoding, derived from the node table by asking it.

The scoped grammar needs, for every PCG function, which kinds of value each argument slot takes and
what kind of value the call then gives. Nothing here restates a node: each candidate argument kind is
turned into a representative type, and the table's own overload resolution (`accepts`, tried in
FUNCTIONS order) and result rules (`result_type`) say whether the call is legal and what it makes.

Kinds ("classes") are what a grammar nonterminal guarantees about its value:
- geometry: `mesh`, `curve`, `points` (the value surely holds that component), `inst_mesh`,
  `inst_curve`, `inst_points` (instances of such), and `geo` (some geometry);
- scalars: `f` (a number: float or int), `i` (an int), `b` (a bool), `v` (a vector), and in slots
  that broadcast a number to a vector, `vf` (a vector or a number).
A `geo` operand is represented by the empty geometry: every result rule is monotone in the
components of its operands, so what the call surely holds with nothing in is surely held with more.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import cache

from proc3d.ir import table
from proc3d.ir.schema import In, NodeDef, Opt
from proc3d.ir.types import (
    ANY,
    BOOL,
    EMPTY,
    FLOAT,
    GEOMETRY,
    INT,
    VECTOR,
    GeometryType,
    ScalarType,
    Type,
)

COMPONENTS = ("mesh", "curve", "points")
GEOMETRY_CLASSES = ("geo", *COMPONENTS, *(f"inst_{k}" for k in COMPONENTS))
SCALAR_CLASSES = ("f", "i", "b", "v")
NONE = "none"  # an optional geometry input left out

_SCALAR_REP: dict[str, Type] = {"f": FLOAT, "i": INT, "b": BOOL, "v": VECTOR, "vf": VECTOR}


def representative(cls: str) -> Type:
    if cls in _SCALAR_REP:
        return _SCALAR_REP[cls]
    if cls in ("geo", NONE):
        return EMPTY
    if cls.startswith("inst_"):
        return GeometryType(frozenset({"instances"}), frozenset({cls[5:]}))
    return GeometryType(frozenset({cls}))


def classes_of(t: Type) -> frozenset[str]:
    """Every class a value of type `t` belongs to."""
    if isinstance(t, ScalarType):
        return {FLOAT: frozenset({"f"}), INT: frozenset({"i", "f"}), BOOL: frozenset({"b"})}.get(t, frozenset({"v"}))
    out = {"geo"} | {k for k in COMPONENTS if k in t.kinds}
    if "instances" in t.kinds:
        out |= {f"inst_{k}" for k in COMPONENTS if k in t.inner}
    return frozenset(out)


@dataclass(frozen=True)
class Slot:
    """One argument position of a signature: the input, and the class its value must have."""

    input: In
    cls: str
    ranged: bool  # the table bounds it (min/max): a constant outside is PCG032


@dataclass(frozen=True)
class Signature:
    function: str  # the PCG name written in the call
    slots: tuple[Slot, ...]
    options: tuple[Opt, ...]  # options the call may set by keyword (not those its name presets)
    result: frozenset[str]  # classes of the call's value
    positional_only: bool  # overloaded functions: every argument by position (no defaults to guess)


def _slot_classes(inp: In, overloaded: bool, int_closed: bool) -> tuple[str, ...]:
    t = inp.type
    if isinstance(t, GeometryType):
        if t == GEOMETRY:
            picks = GEOMETRY_CLASSES
        else:
            picks = tuple(c for c in GEOMETRY_CLASSES[1:] if representative(c).kinds & t.kinds)  # type: ignore[union-attr]
            if "instances" in t.kinds:
                picks += tuple(c for c in GEOMETRY_CLASSES if c.startswith("inst_") and c not in picks)
        return (*picks, NONE) if inp.optional_geometry else picks
    if t == ANY:
        return (*SCALAR_CLASSES, *GEOMETRY_CLASSES, *((NONE,) if inp.optional_geometry else ()))
    if t == FLOAT:
        return ("f", "i") if int_closed else ("f",)
    if t == VECTOR:
        return ("v", "f") if overloaded else ("vf",)
    return ("i",) if t == INT else ("b",)


def _resolve(function: str, reps: list[Type]) -> NodeDef | None:
    # The table's overload order: the first candidate whose inputs take these types.
    return next((n for n in table.FUNCTIONS.get(function, ()) if table.accepts(n, reps)), None)


def _node_signatures(function: str, node: NodeDef) -> list[Signature]:
    candidates = table.FUNCTIONS[function]
    overloaded = len(candidates) > 1
    preset = table.resolve_alias(function, node)
    options = tuple(o for o in node.options if o.name not in preset)
    attrs = {o.name: o.default for o in node.options} | preset
    per_input = [_slot_classes(i, overloaded, node.int_closed) for i in node.inputs]
    if node.variadic:
        return []  # join: its own rule in the grammar (any number of operands)
    out: dict[tuple[str, ...], Signature] = {}
    for combo in itertools.product(*per_input):
        reps = [representative(c) for c in combo]
        if _resolve(function, reps) is not node:
            continue
        result = node.result_type(reps, attrs)
        if isinstance(result, str):
            continue
        slots = tuple(
            Slot(i, c, i.min is not None or i.max is not None) for i, c in zip(node.inputs, combo, strict=True)
        )
        out[combo] = Signature(function, slots, options, classes_of(result), overloaded)
    return list(out.values())


def _sugar_signatures() -> list[Signature]:
    transform = table.NODES[table.SUGARS["T"].expands_to]
    out = []
    for sugar in table.SUGAR:
        for cls in GEOMETRY_CLASSES:
            reps = [representative(cls), VECTOR, VECTOR, VECTOR]
            result = transform.result_type(reps, {})
            assert not isinstance(result, str)
            slots = (Slot(sugar.inputs[0], cls, False), *(Slot(i, "f", False) for i in sugar.inputs[1:]))
            out.append(Signature(sugar.name, slots, (), classes_of(result), positional_only=True))
    return out


@cache
def signatures() -> tuple[Signature, ...]:
    """Every (function, argument classes) the table accepts, with the classes of its result."""
    out: list[Signature] = []
    for function, nodes in table.FUNCTIONS.items():
        for node in nodes:
            out.extend(_node_signatures(function, node))
    return (*out, *_sugar_signatures())


@cache
def variadic_functions() -> tuple[tuple[str, NodeDef], ...]:
    return tuple((f, n) for f, nodes in table.FUNCTIONS.items() for n in nodes if n.variadic)
