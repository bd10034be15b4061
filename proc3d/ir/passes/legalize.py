"""Pass `legalize`: the per-target hook. Expands every node the target cannot express natively.

A node with a `lowering` in the node table (torus, mirror, array) has no single Blender node; it is
replaced by its lowering unless the target names it in `native` (OpenSCAD keeps `mirror`, say).
A target may add rules of its own, run after the expansions.
"""

from __future__ import annotations

from collections.abc import Sequence

from proc3d.ir.build import node, retyped
from proc3d.ir.core import Op, Program
from proc3d.ir.rewrite import Pat, Rule, graph_rewrite
from proc3d.ir.table import NODES

NAME = "legalize"


def _expand(op: Op) -> Op | None:
    nd = NODES.get(op.name)
    if nd is None or nd.lowering is None:
        return None
    out = nd.lowering(node, op.operands, dict(op.attrs))
    assert out.type == op.type or op.name == "array", (op, out)
    return out


def expansion_rules(native: frozenset[str]) -> tuple[Rule, ...]:
    lowered = tuple(sorted(n.name for n in NODES.values() if n.lowering and n.name not in native))
    return (Rule("expand-lowering", Pat(lowered, name="op"), _expand),) if lowered else ()


def run(program: Program, native: frozenset[str] = frozenset(), extra: Sequence[Rule] = ()) -> Program:
    return graph_rewrite(program, (*expansion_rules(native), *extra), retype=retyped)
