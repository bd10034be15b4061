"""Building node ops from the table: fills in option defaults and derives the result type."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from proc3d.ir.core import AttrValue, Op
from proc3d.ir.schema import NodeDef
from proc3d.ir.types import INT, GeometryType, ScalarType, Type, field_of, is_field, single


def result_type(node: NodeDef, types: Sequence[Type], attrs: Mapping[str, AttrValue]) -> Type | str:
    """The result type for these operand types. A value computed from a field is a field of the type
    the single-value rule gives (`index * 0.5` is a float field); a geometry node's field inputs are
    consumed, so its result stays geometry (`misplaced_fields` says which inputs may take one)."""
    singles = [single(t) for t in types]
    if node.int_closed and singles and all(t == INT for t in singles):
        t: Type | str = INT
    else:
        t = node.result_type(singles, attrs)
    if isinstance(t, ScalarType) and any(is_field(x) for x in types):
        return field_of(t)
    return t


def misplaced_fields(node: NodeDef, types: Sequence[Type], attrs: Mapping[str, AttrValue]) -> list[int]:
    """The operands that are fields where the node needs one value (a cube's size, a geometry
    switch's condition): every input of a node that makes a value takes a field, and a geometry
    node's only its `field` inputs, which it evaluates per element."""
    if not any(is_field(t) for t in types):
        return []
    if isinstance(result_type(node, types, attrs), ScalarType):
        return []
    inputs = [node.inputs[0]] * len(types) if node.variadic else node.inputs
    return [i for i, (inp, t) in enumerate(zip(inputs, types, strict=True)) if is_field(t) and not inp.field]


def full_attrs(node: NodeDef, attrs: Mapping[str, AttrValue] | None = None) -> dict[str, AttrValue]:
    out: dict[str, AttrValue] = {o.name: o.default for o in node.options}
    out.update(attrs or {})
    return out


def node(name: str, operands: Sequence[Op], attrs: Mapping[str, AttrValue] | None = None) -> Op:
    """An op for table node `name`. For code that builds well-typed graphs (lowerings, passes)."""
    from proc3d.ir.table import NODES

    nd = NODES[name]
    all_attrs = full_attrs(nd, attrs)
    t = result_type(nd, [o.type for o in operands], all_attrs)
    if isinstance(t, str):
        raise TypeError(f"ill-typed {name}: {t}")
    return Op.make(name, operands, all_attrs, t)


def retyped(old: Op, new: Op) -> Op:
    """A geometry op whose operands were narrowed (a switch folded to one branch) gets the narrower
    type its node's result rule gives; the stale wider one would fail verification downstream.
    The rewrite engine's `retype` hook for the passes (it knows no table itself)."""
    # A field whose operands folded to constants (index ** 0 is 1.0) is one value again, too.
    if [a.type for a in old.operands] == [b.type for b in new.operands]:
        return new
    from proc3d.ir.table import NODES

    nd = NODES.get(new.name)
    if nd is None:
        return new
    want = result_type(nd, [o.type for o in new.operands], dict(new.attrs))
    return new.replace(type=want) if isinstance(want, GeometryType | ScalarType) and want != new.type else new
