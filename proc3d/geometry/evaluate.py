"""The reference evaluator: runs a legalized program on numbers and geometry.

Value nodes run their node-table `fold` (Blender's safe math); geometry nodes run their kernel.
`Evaluator` keeps every op's last value and, given the parameters that changed, recomputes only
the ops downstream of them: the basis of live edits.
"""

from __future__ import annotations

import weakref
from collections.abc import Iterable, Mapping
from typing import Any, NoReturn

from proc3d.diagnostics import Diagnostics, PCGError
from proc3d.geometry.data import EMPTY, GeometrySet, Instances, Mesh
from proc3d.geometry.kernels import KERNELS, SIZES, NotEvaluableError
from proc3d.geometry.operations import realize
from proc3d.ir.core import Op, Program, Value
from proc3d.ir.passes import dce, fold, legalize
from proc3d.ir.safe_math import as_socket, f32
from proc3d.ir.table import NODES
from proc3d.ir.types import FLOAT
from proc3d.optional import MissingLibraryError


def prepare(program: Program) -> Program:
    """Legalize for the evaluator: every node with a lowering is expanded to kernels it has.

    The program is already checked and folded (`proc3d.check`), so when it has nothing to lower it
    is used as it is: that keeps the cold start of a live edit short."""
    if not any(NODES[op.name].lowering is not None for op in program.body if op.name in NODES):
        return program
    done = _PREPARED.get(program)
    if done is None:
        done = _PREPARED[program] = dce.run(fold.run(legalize.run(program, frozenset())))
    return done


_PREPARED: weakref.WeakKeyDictionary[Program, Program] = weakref.WeakKeyDictionary()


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
        # The dirty ops of each parameter, in evaluation order, as positions into `self.ops`.
        self._order = {op: i for i, op in enumerate(self.ops)}
        self._labels: dict[Op, tuple[Any, Any, tuple[str, ...]]] = {}
        self._steps = [self._step(op) for op in self.ops]
        self._dirty = {name: [self._order[op] for op in ops] for name, ops in users.items()}

    def run(self, params: Mapping[str, Value], changed: Iterable[str] | None = None) -> GeometrySet:
        """Evaluate with `params`; with `changed`, only what depends on those parameters."""
        if changed is None or not self.values:
            todo: Iterable[int] = range(len(self.ops))
        else:
            names = list(changed)
            if len(names) == 1:  # a slider moved: its ops, already in order
                todo = self._dirty.get(names[0], [])
            else:
                todo = sorted({i for name in names for i in self._dirty.get(name, ())})
        values, ops, steps = self.values, self.ops, self._steps
        for i in todo:
            values[ops[i]] = steps[i](params)
        out = values[self.program.output]
        return out if isinstance(out, GeometrySet) else EMPTY

    def _step(self, op: Op) -> Any:
        """A closure computing `op` from the current values: the per-op dispatch, done once."""
        values = self.values
        operands = op.operands
        if op.name == "const":
            v = _f32(op.value, op)
            return lambda params: v
        if op.name == "param":
            pname = str(op.attr("name"))
            return lambda params: _f32(params[pname], op)
        if op.name == "empty":
            return lambda params: EMPTY
        nd = NODES[op.name]
        if nd.fold is not None:
            fold, options = nd.fold, [op.attr(o.name) for o in nd.options]
            if op.type == FLOAT:
                return lambda params: f32(fold(*[values[o] for o in operands], *options))  # type: ignore[arg-type]
            return lambda params: _f32(fold(*[values[o] for o in operands], *options), op)
        kernel, attrs = KERNELS[op.name], dict(op.attrs)
        size = SIZES.get(op.name)
        name = self.program.names.get(op)
        return lambda params: self._eval(op, [values[o] for o in operands], kernel, attrs, size, name)

    def _refuse(self, op: Op, message: str, hint: str) -> NoReturn:
        d = Diagnostics(self.program.source)
        d.error("PCG400", message, self.program.spans.get(op), hint)
        raise PCGError(d.items, self.program.source)

    def _eval(self, op: Op, args: list[Any], kernel: Any, attrs: dict[str, Any], size: Any, name: str | None) -> Any:
        expected = size(args) if size is not None else 0
        if expected > self.vertex_limit:
            self._refuse(
                op,
                f"{op.name} would make {expected:,} vertices, over the limit of {self.vertex_limit:,}",
                "lower the counts, or raise the limit: proc3d.load(path, vertex_limit=N)",
            )
        try:
            value = kernel(args, attrs)
        except MissingLibraryError as err:  # a node that needs an optional library: point at it
            raise err.at(self.program.spans.get(op), self.program.source) from None
        except NotEvaluableError as err:
            self._refuse(
                op,
                f"the reference evaluator cannot compute {err.args[0]}",
                "the `ir` target still compiles the program; live edits and mesh targets need the evaluator",
            )
        if not name or not isinstance(value, GeometrySet):
            return value
        mesh = value.mesh
        if mesh is not None and value.curves is None and not value.instances:
            # Live edits give the same faces again: reuse this op's labels when they are the same object.
            last = self._labels.get(op)
            if last is None or last[0] is not mesh.face_part:
                labelled = mesh.labelled(name)
                last = (mesh.face_part, labelled.face_part, labelled.parts)
                self._labels[op] = last
            return GeometrySet(Mesh(mesh.vertices, mesh.face_sizes, mesh.corners, mesh.edges, last[1], last[2]))
        return label(value, name)


def _f32(v: Any, op: Op) -> Any:
    return as_socket(v, str(op.type))  # float32, as Blender holds it (safe_math.as_socket says why)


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
