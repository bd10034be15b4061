"""Pass `ranges`: operands bound outside a node's range are treated as Blender treats them.

It runs after `specialize` has bound the parameters and `fold` has computed what they feed, so
every such operand is a constant derived from a parameter value (a constant written out of range
was refused before, PCG032). Per the input's policy (proc3d.ir.ranges) the node becomes empty, or
its geometry input, or takes the clamped value, or stays as it is; each case is a warning (PCG110)
at the node's line. The reference evaluator applies the same rule during live edits.
"""

from __future__ import annotations

from proc3d.diagnostics import merged
from proc3d.ir import ranges
from proc3d.ir.build import retyped
from proc3d.ir.core import Op, Program, const, empty
from proc3d.ir.rewrite import Pat, Rule, graph_rewrite
from proc3d.ir.schema import NodeDef
from proc3d.ir.table import NODES
from proc3d.ir.types import ScalarType

NAME = "ranges"


def run(program: Program) -> Program:
    found: list[tuple[Op, NodeDef, ranges.Settled]] = []

    def settle(op: Op) -> Op | None:
        nd = NODES.get(op.name)
        positions = ranged_positions(nd, op)
        if nd is None or not positions or not all(op.operands[i].is_const for i in positions):
            return None
        settled = ranges.settle(nd, [o.value if o.is_const else None for o in op.operands], positions)
        if settled is None:
            return None
        found.append((op, nd, settled))
        if settled.policy == "empty":
            return empty()
        if settled.policy == "unchanged":
            return op.operands[0]
        if settled.policy == "clamp":
            operands = tuple(
                const(settled.values[i], o.type) if i in positions and isinstance(o.type, ScalarType) else o  # type: ignore[arg-type]
                for i, o in enumerate(op.operands)
            )
            return op.replace(operands)
        return None  # raw: Blender computes with the value; only the warning remains

    # The pipeline runs dce first, so every op met here reaches the output.
    out = graph_rewrite(program, (Rule("derived-range", Pat(name="op"), settle),), retype=retyped)
    notes = [w for op, nd, s in found for w in ranges.warnings(nd, s, out.spans.get(op))]
    return out.with_(warnings=merged(out.warnings, notes)) if notes else out


_POSITIONS: dict[tuple[str, tuple[tuple[str, object], ...]], tuple[int, ...]] = {}


def ranged_positions(nd: NodeDef | None, op: Op) -> tuple[int, ...]:
    if nd is None:
        return ()
    key = (nd.name, op.attrs)
    if key not in _POSITIONS:
        _POSITIONS[key] = ranges.ranged_inputs(nd, dict(op.attrs))
    return _POSITIONS[key]
