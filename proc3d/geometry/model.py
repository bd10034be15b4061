"""Live parametric editing: a loaded program, its current parameter values, undo and redo.

model = proc3d.load("examples/table.pcg")
model.set(leg_height=1.0)      # checked; a bad value raises PCGError and changes nothing
mesh = model.mesh()            # only what depends on leg_height is recomputed
model.curves()                 # the curves the output holds (outlines, paths), which mesh() leaves out
model.warnings                 # what that evaluation settled as Blender does (PCG110)
model.undo(); model.redo()

The model computes what the baked targets compute at the same values: an input driven outside
its range is settled by the same rule (a warning, PCG110, in `warnings`), and a result no socket
holds raises the same diagnostic (PCG034) from `mesh()`.
"""

from __future__ import annotations

import builtins
from typing import Any

from proc3d.diagnostics import Diagnostic, Diagnostics
from proc3d.geometry.data import Curves, GeometrySet, Mesh
from proc3d.geometry.evaluate import DEFAULT_FACE_LIMIT, DEFAULT_VERTEX_LIMIT, Evaluator
from proc3d.geometry.operations import realize
from proc3d.ir.core import Program, Value
from proc3d.ir.passes import specialize


class Model:
    def __init__(self, program: Program, vertex_limit: int | None = None, face_limit: int | None = None) -> None:
        self.program = program
        self._evaluator = Evaluator(program, vertex_limit or DEFAULT_VERTEX_LIMIT, face_limit or DEFAULT_FACE_LIMIT)
        self._values: dict[str, Value] = {p.name: p.default for p in program.params}
        self._undo: list[dict[str, Value]] = []
        self._redo: list[dict[str, Value]] = []
        self._pending: builtins.set[str] | None = None  # None: nothing evaluated yet
        self._geometry: GeometrySet | None = None

    @property
    def params(self) -> list[dict[str, object]]:
        """The same contract as `pcgc params --json`, with each parameter's current value."""
        return [p.to_dict() | {"value": jsonable(self._values[p.name])} for p in self.program.params]

    @property
    def values(self) -> dict[str, Value]:
        return dict(self._values)

    def set(self, /, **values: Any) -> None:  # positional-only: a parameter may be named `self`
        d = Diagnostics(self.program.source)
        checked = specialize.check_values(self.program, values, d)
        d.raise_if_errors()  # nothing has changed yet
        changed = {k for k, v in checked.items() if self._values[k] != v}
        if not changed:
            return
        self._undo.append(dict(self._values))
        self._redo.clear()
        self._apply(checked, changed)

    def undo(self) -> bool:
        """Step back to the previous parameter state; False when there is none."""
        return self._step(self._undo, self._redo)

    def redo(self) -> bool:
        """Step forward again after an undo; False when there is nothing to redo."""
        return self._step(self._redo, self._undo)

    def _step(self, source: list[dict[str, Value]], target: list[dict[str, Value]]) -> bool:
        if not source:
            return False
        target.append(dict(self._values))
        state = source.pop()
        self._apply(state, {k for k in state if state[k] != self._values[k]})
        return True

    def _apply(self, values: dict[str, Value], changed: builtins.set[str]) -> None:
        self._values.update(values)
        if self._pending is not None:
            self._pending |= changed
        self._geometry = None

    @property
    def warnings(self) -> list[Diagnostic]:
        """The warnings of the last `mesh()`: inputs computed outside their range (PCG110)."""
        return self._evaluator.warnings

    def mesh(self) -> Mesh:
        """The output's faces, instances realized; curves are in `curves()`."""
        geo = self.geometry()
        return geo.mesh if geo.mesh is not None else _EMPTY_MESH

    def curves(self) -> Curves:
        """The output's curves, instances realized: each spline's points, whether it is closed, and its part."""
        geo = self.geometry()
        return geo.curves if geo.curves is not None else _NO_CURVES

    def geometry(self) -> GeometrySet:
        """The output with its instances realized: mesh and curves, as Realize Instances leaves them."""
        if self._geometry is None:
            changed = self._pending if self._pending is not None else None
            self._geometry = realize(self._evaluator.run(self._values, changed))
            self._pending = set()
        return self._geometry


_EMPTY_MESH = Mesh()
_NO_CURVES = Curves()


def jsonable(v: Value) -> object:
    """A value as JSON holds it (a vector as a list)."""
    return list(v) if isinstance(v, tuple) else v
