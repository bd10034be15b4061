"""Typed ops for table nodes, as the lowering builds them: the result type checked (PCG020), the
implicit conversions PCG makes (int → float, number → vector, degrees → radians), and the span
each op is reported at."""

from __future__ import annotations

import math
from collections.abc import Sequence

from proc3d.diagnostics import Diagnostics, Span
from proc3d.ir import table
from proc3d.ir.build import full_attrs, result_type
from proc3d.ir.core import AttrValue, Op, const
from proc3d.ir.schema import NodeDef
from proc3d.ir.types import ANY, FLOAT, INT, VECTOR, ScalarType, single

_DEG = math.pi / 180.0


class OpBuilder:
    def __init__(self, diags: Diagnostics) -> None:
        self.diags = diags
        self.spans: dict[Op, Span] = {}

    def node(self, node: NodeDef, ops: Sequence[Op], attrs: dict[str, AttrValue], span: Span) -> Op | None:
        all_attrs = full_attrs(node, attrs)
        t = result_type(node, [o.type for o in ops], all_attrs)
        if isinstance(t, str):
            self.diags.error("PCG020", t, span, _type_hint(node))
            return None
        if single(t) == FLOAT and any(i.type == ANY for i in node.inputs):
            # An input of any type takes the result's: switch(c, 1, 2.5) is a float switch of 1.0 and 2.5.
            ops = [self.convert(o, FLOAT) if i.type == ANY else o for i, o in zip(node.inputs, ops, strict=True)]
        op = Op.make(node.name, ops, all_attrs, t)
        self.spans.setdefault(op, span)
        return op

    def core(self, name: str, ops: Sequence[Op], span: Span) -> Op:
        """A node the lowering itself inserts (conversions, realize): well-typed by construction."""
        op = self.node(table.NODES[name], ops, {}, span)
        assert op is not None, name
        return op

    def convert(self, op: Op, want: ScalarType, span: Span | None = None) -> Op:
        if single(op.type) == want or want != VECTOR:
            return const(float(op.value)) if op.is_const and want == FLOAT and op.type == INT else op  # type: ignore[arg-type]
        if op.is_const:
            return const(op.value, VECTOR)
        return self.core("combine_xyz", [op, op, op], span or Span.point(1, 1))

    def vector_of(self, x: Op, y: Op, z: Op, span: Span) -> Op:
        if x.is_const and y.is_const and z.is_const:
            return const((float(x.value), float(y.value), float(z.value)))  # type: ignore[arg-type]
        return self.core("combine_xyz", [x, y, z], span)

    def radians(self, v: Op, span: Span) -> Op:
        if single(v.type) != VECTOR:  # a single angle (arc's start_angle)
            if v.is_const:
                return const(float(v.value) * _DEG)  # type: ignore[arg-type]
            return self.core("math.multiply", [v, const(_DEG)], span)
        if v.is_const:
            return const(tuple(c * _DEG for c in v.value))  # type: ignore[union-attr,arg-type]
        return self.core("vector.scale", [v, const(_DEG)], span)


# What to say when a node's result rule refuses its operand types, where the generic line is not enough.
_TYPE_HINTS = {
    "switch": "give both branches the same type: two shapes, or two numbers",
    "join": "join takes shapes only",
}


def _type_hint(node: NodeDef) -> str:
    return _TYPE_HINTS.get(node.name, f"docs/nodes.md lists what {node.overload or node.name} takes")
