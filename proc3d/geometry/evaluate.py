"""The reference evaluator: runs a legalized program on numbers and geometry.

Value nodes run their node-table `fold` through `proc3d.ir.compute` (Blender's safe math, in
float32, refusing results no socket holds); geometry nodes run their kernel. `Evaluator` keeps
every op's last value and, given the parameters that changed, recomputes only the ops downstream
of them: the basis of live edits.

Three checks keep hostile programs from crashing or exhausting the machine, each the same rule as
the baked targets apply, so a live edit and `pcgc --target stl` agree:
- an operand outside its input's range is settled by the node's policy (`proc3d.ir.ranges`), with a
  warning kept in `Evaluator.warnings`;
- every node's output is counted against the budget before its kernel runs (`budget`);
- a value no Blender socket holds (`compute.UnrepresentableError`), or geometry whose coordinates
  leave float32, becomes an `Invalid` value naming its node: it passes through the ops that use it
  (a switch may still choose the other branch, as Blender's lazy switch does) and is raised as a
  diagnostic (PCG034) only if it reaches the output.
"""

from __future__ import annotations

import weakref
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from typing import Any, NoReturn

import numpy as np

from proc3d.diagnostics import Diagnostic, Diagnostics, PCGError
from proc3d.geometry import fields
from proc3d.geometry.budget import DEFAULT_FACE_LIMIT, DEFAULT_VERTEX_LIMIT, NOTHING, Budget
from proc3d.geometry.data import EMPTY, Curves, GeometrySet, Instances, Mesh, NotEvaluableError
from proc3d.geometry.kernels import KERNELS, Kernel
from proc3d.geometry.operations import realize
from proc3d.ir import compute, ranges
from proc3d.ir.core import BUILTINS, Op, Program, Value
from proc3d.ir.passes import dce, fold, legalize
from proc3d.ir.safe_math import F32_MAX, as_socket
from proc3d.ir.table import NODES
from proc3d.ir.types import ScalarType, is_field, single
from proc3d.optional import MissingLibraryError

__all__ = ["DEFAULT_FACE_LIMIT", "DEFAULT_VERTEX_LIMIT", "Evaluator", "computes", "evaluate", "prepare"]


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


@dataclass(frozen=True)
class Invalid:
    """A value that could not be computed: carries the diagnostic to raise if it reaches the output."""

    diagnostic: Diagnostic


class Evaluator:
    def __init__(
        self, program: Program, vertex_limit: int = DEFAULT_VERTEX_LIMIT, face_limit: int = DEFAULT_FACE_LIMIT
    ) -> None:
        self.vertex_limit = vertex_limit
        self.program = prepare(program)
        self.ops = self.program.live()
        self.values: dict[Op, Any] = {}
        self.budget = Budget(vertex_limit, face_limit)
        self._warnings: dict[Op, list[Diagnostic]] = {}  # per op, from its last evaluation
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

    @property
    def warnings(self) -> list[Diagnostic]:
        """What the last evaluation settled as Blender does (inputs outside their ranges, PCG110),
        for the ops that reached the output: a switch branch not taken does not count, as the
        baked targets fold it away before they look."""
        if not self._warnings:
            return []
        reached = self._reached()
        return [w for op in self.ops if op in reached for w in self._warnings.get(op, ())]

    def _reached(self) -> set[Op]:
        seen: set[Op] = set()
        stack = [self.program.output]
        while stack:
            op = stack.pop()
            if op in seen:
                continue
            seen.add(op)
            if op.name == "switch" and not isinstance(self.values.get(op.operands[0]), Invalid):
                cond, on_true, on_false = op.operands
                stack += [cond, on_true if self.values.get(cond) else on_false]
            else:
                stack += op.operands
        return seen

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
        # Overflow to inf is detected below and reported at its node; numpy's warnings would only
        # be noise on stderr on the way there.
        with np.errstate(all="ignore"):
            for i in todo:
                values[ops[i]] = steps[i](params)
        out = values[self.program.output]
        if isinstance(out, Invalid):
            raise PCGError([out.diagnostic], self.program.source)
        if isinstance(out, GeometrySet) and not _finite(out):
            self._raise_nonfinite()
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
        if op.name in fields.INPUTS:
            f = fields.input_field(op.name)
            return lambda params: f
        nd = NODES[op.name]
        if nd.fold is not None:
            assert isinstance(op.type, ScalarType)
            # An operand already held as its input's kind (a float into a float input) needs no
            # rounding again: None tells compute to take it as it is. Live edits run this per op.
            kinds: list[str | None] = [
                None if k == str(o.type) else k
                for k, o in zip(compute.operand_kinds(nd, [o.type for o in operands]), operands, strict=True)
            ]
            options = [op.attr(o.name) for o in nd.options]
            result, span = single(op.type), self.program.spans.get(op)
            assert isinstance(result, ScalarType)
            per_element = op.type != result  # a field: computed on the consuming node's elements

            def value(params: Mapping[str, Value]) -> Any:
                args = [values[o] for o in operands]
                for a in args:
                    if isinstance(a, Invalid):
                        return a
                if per_element:
                    return fields.per_element(nd, result, kinds, args, options, span)
                try:
                    return compute.compute(nd, result, kinds, args, options)
                except compute.UnrepresentableError as err:
                    return Invalid(compute.diagnostic(err, span))

            return value
        if op.name == "switch":  # lazy as Blender's: only the chosen branch's failure matters
            cond, on_true, on_false = operands

            switch_name = self.program.names.get(op)
            if is_field(op.type):  # a value per element: chosen per element
                kind = single(op.type).name  # type: ignore[union-attr]

                def choose_each(params: Mapping[str, Value]) -> Any:
                    args = [values[o] for o in operands]
                    invalid = next((a for a in args if isinstance(a, Invalid)), None)
                    return invalid or fields.switch(kind, *args)

                return choose_each

            def choose(params: Mapping[str, Value]) -> Any:
                c = values[cond]
                chosen = c if isinstance(c, Invalid) else values[on_true] if c else values[on_false]
                return self._labelled(op, chosen, switch_name)

            return choose
        kernel, attrs = KERNELS[op.name], dict(op.attrs)
        name = self.program.names.get(op)
        positions = ranges.ranged_inputs(nd, attrs)
        return lambda params: self._eval(op, [values[o] for o in operands], kernel, attrs, name, positions)

    def _refuse(self, op: Op, message: str, hint: str) -> NoReturn:
        d = Diagnostics(self.program.source)
        d.error("PCG400", message, self.program.spans.get(op), hint)
        raise PCGError(d.items, self.program.source)

    def _eval(
        self,
        op: Op,
        args: list[Any],
        kernel: Kernel,
        attrs: dict[str, Any],
        name: str | None,
        positions: tuple[int, ...],
    ) -> Any:
        for a in args:
            if isinstance(a, Invalid):
                return a
        self._warnings.pop(op, None)
        if positions:
            settled = ranges.settle(NODES[op.name], args, positions)
            if settled is not None:
                self._warnings[op] = ranges.warnings(NODES[op.name], settled, self.program.spans.get(op))
                if settled.policy == "empty":
                    self.budget.claim(op, NOTHING)
                    return EMPTY
                if settled.policy == "unchanged":
                    self.budget.claim(op, NOTHING)
                    return args[0]
                args = list(settled.values)
        if op.name == "boolean" and not all(_finite(a) for a in args):
            self._raise_nonfinite()  # manifold3d must never see inf; the culprit is upstream
        bound = kernel.node.bind(args)
        refused = self.budget.claim(op, kernel.size(bound))
        if refused is not None:
            self._refuse(
                op,
                f"{op.name} {refused}",
                "lower the counts (or the number of such nodes); from Python, raise the limit: "
                "proc3d.load(path, vertex_limit=N)",
            )
        try:
            value = kernel.make(bound, attrs)
        except MissingLibraryError as err:  # a node that needs an optional library: point at it
            raise err.at(self.program.spans.get(op), self.program.source) from None
        except NotEvaluableError as err:
            self._refuse(
                op,
                f"the reference evaluator cannot compute {err.args[0]}",
                "the `ir` target still compiles the program; live edits and mesh targets need the evaluator",
            )
        except fields.FieldError as err:
            if err.diagnostic is not None:  # a value node refused an element's result (PCG034)
                return Invalid(err.diagnostic)
            self._refuse(op, f"the reference evaluator cannot compute {err}", "use another field input here")
        return self._labelled(op, value, name)

    def _labelled(self, op: Op, value: Any, name: str | None) -> Any:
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

    def _raise_nonfinite(self) -> NoReturn:
        # The first geometry op (in evaluation order) whose own output left float32 made it.
        for op in self.ops:
            v = self.values.get(op)
            if isinstance(v, GeometrySet) and not _finite(v):
                d = Diagnostic(
                    compute.CODE,
                    f"{op.name} makes coordinates beyond what Blender's 32-bit floats hold (about 3.4e38)",
                    self.program.spans.get(op),
                    "keep sizes, offsets and scales smaller; if they come from parameters, narrow their ranges",
                )
                raise PCGError([d], self.program.source)
        raise AssertionError("no op made the non-finite geometry")


def _finite(geo: Any) -> bool:
    """Every coordinate of `geo` (and of what it instances, through their transforms) in float32."""
    if not isinstance(geo, GeometrySet):
        return True
    arrays = []
    if geo.mesh is not None and len(geo.mesh.vertices):
        arrays.append(geo.mesh.vertices)
    if geo.curves is not None:
        arrays += [s.points for s in geo.curves.splines if len(s.points)]
    arrays += [i.transforms for i in geo.instances if len(i.transforms)]
    if not all(bool(np.abs(a).max() <= F32_MAX) for a in arrays):  # NaN compares False: caught too
        return False
    return all(_finite(i.geometry) for i in geo.instances)


def _f32(v: Any, op: Op) -> Any:
    return as_socket(v, str(op.type))  # float32, as Blender holds it (safe_math.as_socket says why)


def label(geo: GeometrySet, name: str) -> GeometrySet:
    """Give `name` to every face and spline not already in a (more deeply) named part, instances included."""
    mesh = geo.mesh.labelled(name) if geo.mesh is not None else None
    curves = geo.curves
    if curves is not None and any(not s.part for s in curves.splines):
        curves = Curves(tuple(s if s.part else replace(s, part=name) for s in curves.splines))
    inst = tuple(Instances(label(i.geometry, name), i.transforms) for i in geo.instances)
    return GeometrySet(mesh, curves, inst)


def computes(op: Op) -> bool:
    """Whether the evaluator computes an op of a legalized program: the inputs, a value node (its
    fold), `switch`, or a geometry node with a kernel. What the targets made from its mesh support."""
    if op.name in BUILTINS or op.name == "switch" or op.name in KERNELS or op.name in fields.INPUTS:
        return True
    return op.name in NODES and NODES[op.name].fold is not None


def evaluate(
    program: Program, params: Mapping[str, Value] | None = None, vertex_limit: int = DEFAULT_VERTEX_LIMIT
) -> Mesh:
    """The mesh a program makes at the given (checked) parameter values, instances realized."""
    values = {p.name: p.default for p in program.params}
    values.update(params or {})
    geo = realize(Evaluator(program, vertex_limit).run(values))
    return geo.mesh if geo.mesh is not None else Mesh()
