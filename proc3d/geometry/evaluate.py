"""The reference evaluator: runs a legalized program on numbers and geometry.

Value nodes run their node-table `fold` (Blender's safe math); geometry nodes run their kernel.
`Evaluator` keeps every op's last value and, given the parameters that changed, recomputes only
the ops downstream of them: the basis of live edits.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any, NoReturn

import numpy as np

from proc3d.diagnostics import Diagnostics, PCGError
from proc3d.geometry.data import EMPTY, GeometrySet, Instances, Mesh
from proc3d.geometry.kernels import KERNELS, SIZES, NotEvaluableError
from proc3d.geometry.operations import realize
from proc3d.ir.core import Op, Program, Value
from proc3d.ir.passes import PipelineOptions, run_pipeline
from proc3d.ir.table import NODES
from proc3d.ir.types import FLOAT, VECTOR


def prepare(program: Program) -> Program:
    """Legalize for the evaluator: every node with a lowering is expanded to kernels it has."""
    return run_pipeline(program, PipelineOptions(native=frozenset()))


DEFAULT_VERTEX_LIMIT = 10_000_000


class Evaluator:
    def __init__(self, program: Program, vertex_limit: int = DEFAULT_VERTEX_LIMIT) -> None:
        self.vertex_limit = vertex_limit
        self.program = prepare(program)
        self.ops = self.program.live()
        self.values: dict[Op, Any] = {}
        # For each parameter, the ops that depend on it (in evaluation order).
        users: dict[str, list[Op]] = {}
        deps: dict[Op, set[str]] = {}
        for op in self.ops:
            names = {str(op.attr("name"))} if op.name == "param" else set()
            for o in op.operands:
                names |= deps[o]
            deps[op] = names
            for n in names:
                users.setdefault(n, []).append(op)
        self.users = users

    def run(self, params: Mapping[str, Value], changed: Iterable[str] | None = None) -> GeometrySet:
        """Evaluate with `params`; with `changed`, only what depends on those parameters."""
        if changed is None or not self.values:
            todo: Iterable[Op] = self.ops
        else:
            dirty = {op for name in changed for op in self.users.get(name, ())}
            todo = [op for op in self.ops if op in dirty]
        for op in todo:
            self.values[op] = self._eval(op, params)
        out = self.values[self.program.output]
        return out if isinstance(out, GeometrySet) else EMPTY

    def _refuse(self, op: Op, message: str, hint: str) -> NoReturn:
        d = Diagnostics(self.program.source)
        d.error("PCG400", message, self.program.spans.get(op), hint)
        raise PCGError(d.items, self.program.source)

    def _eval(self, op: Op, params: Mapping[str, Value]) -> Any:
        if op.name == "const":
            return _f32(op.value, op)
        if op.name == "param":
            return _f32(params[str(op.attr("name"))], op)
        if op.name == "empty":
            return EMPTY
        args = [self.values[o] for o in op.operands]
        nd = NODES[op.name]
        if nd.fold is not None:
            return _f32(nd.fold(*args, *(op.attr(o.name) for o in nd.options)), op)
        expected = SIZES[op.name](args) if op.name in SIZES else 0
        if expected > self.vertex_limit:
            self._refuse(
                op,
                f"{op.name} would make {expected:,} vertices, over the limit of {self.vertex_limit:,}",
                "lower the counts, or raise the limit: proc3d.load(path, vertex_limit=N)",
            )
        try:
            value = KERNELS[op.name](args, dict(op.attrs))
        except NotEvaluableError as err:
            self._refuse(
                op,
                f"the reference evaluator cannot compute {err.args[0]}",
                "the `ir` target still compiles the program; live edits and mesh targets need the evaluator",
            )
        name = self.program.names.get(op)
        return label(value, name) if name and isinstance(value, GeometrySet) else value


def _f32(v: Any, op: Op) -> Any:
    """Round a number or vector to float32, as a Blender socket holds it.

    Blender computes math nodes in float32; rounding each result the same way makes the evaluator
    agree with it where it matters, such as ceil(2.7 / 0.18), which is 16 in float64 but 15 in
    Blender. (Constant folding at compile time stays in float64.)"""
    if op.type == FLOAT:
        return float(np.float32(v))
    if op.type == VECTOR:
        x, y, z = np.asarray(v, dtype=np.float32).tolist()
        return (x, y, z)
    return v


def label(geo: GeometrySet, name: str) -> GeometrySet:
    """Give `name` to every face not already in a (more deeply) named part, instances included."""
    mesh = geo.mesh.labelled(name) if geo.mesh is not None else None
    inst = tuple(Instances(label(i.geometry, name), i.transforms) for i in geo.instances)
    return GeometrySet(mesh, geo.curves, inst)


def evaluate(
    program: Program, params: Mapping[str, Value] | None = None, vertex_limit: int = DEFAULT_VERTEX_LIMIT
) -> Mesh:
    """The mesh a program makes at the given (checked) parameter values, instances realized."""
    values = {p.name: p.default for p in program.params}
    values.update(params or {})
    geo = realize(Evaluator(program, vertex_limit).run(values))
    return geo.mesh if geo.mesh is not None else Mesh()
