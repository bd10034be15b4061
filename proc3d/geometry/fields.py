"""Fields in the reference evaluator: a value per element, computed on the consuming node's domain.

A field is not an array but a function of a `Domain` (the points of a mesh, the control points of
its curves, its instances, its faces): the node that takes it calls it on its own elements, as a
Blender node evaluates the field connected to a diamond socket (docs/language.md, "Fields"). So
`index * 10` given to `instance` counts that node's points and, given to `set_position`, the
vertices of that node's mesh.

Value nodes on fields compute each element exactly as they compute one value (`compute.compute`,
Blender's safe math in float32), so a field and the constant it folds to can never disagree. That
costs a Python call per element and node; the counts fields meet here (a staircase's steps, a
fence's pickets, a mesh's vertices in the thousands) keep it well inside a live edit.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from proc3d.diagnostics import Diagnostic
from proc3d.geometry.data import F64
from proc3d.ir import compute
from proc3d.ir.schema import NodeDef
from proc3d.ir.types import ScalarType

Array = NDArray[Any]

# What an array of each kind holds: floats and vectors as float32 values (in float64 arrays, as the
# evaluator's geometry), ints, bools.
_DTYPES = {"float": np.float64, "int": np.int64, "bool": np.bool_, "vector": np.float64}


@dataclass(frozen=True, eq=False)
class Domain:
    """The elements a field is evaluated on: their count, positions and (when asked) normals."""

    size: int
    position: F64  # size × 3
    normals: Callable[[], F64] | None = None  # computed only when `normal` is used
    what: str = "points"  # for a message when a field input has no meaning here
    stored_rotation: F64 | None = None  # curve_to_points' rotation on mesh vertices (size × 3)

    @property
    def rotation(self) -> F64:
        """The stored "rotation" of each element, 0 where there is none (as Blender reads it)."""
        return np.zeros((self.size, 3)) if self.stored_rotation is None else self.stored_rotation

    @cached_property
    def normal(self) -> F64:
        if self.normals is None:
            raise FieldError(f"`normal` on {self.what}, which have no normal in the reference evaluator")
        return self.normals()


def points(position: F64, what: str) -> Domain:
    return Domain(len(position), position, None, what)


class FieldError(Exception):
    """A field that cannot be computed on this domain; `diagnostic` is set when a value node refused
    a result (PCG034), else the message says what is missing."""

    def __init__(self, message: str, diagnostic: Diagnostic | None = None) -> None:
        super().__init__(message)
        self.diagnostic = diagnostic


@dataclass(frozen=True, eq=False)
class Field:
    """A value per element: `at(domain)` is an array with one row per element."""

    kind: str  # float, int, bool, vector
    at: Callable[[Domain], Array]
    sources: tuple[str, ...] = field(default=())


def values(v: Any, domain: Domain, kind: str) -> Array:
    """`v` (a field or one value) as an array over `domain`: one value is the same for every element."""
    if isinstance(v, Field):
        return v.at(domain)
    if kind == "vector":
        return np.broadcast_to(np.asarray(v, dtype=np.float64), (domain.size, 3))
    return np.full(domain.size, v, dtype=_DTYPES[kind])


INPUTS: dict[str, tuple[str, Callable[[Domain], Array]]] = {
    "index": ("int", lambda d: np.arange(d.size, dtype=np.int64)),
    "position": ("vector", lambda d: d.position),
    "normal": ("vector", lambda d: d.normal),
    "rotation.stored": ("vector", lambda d: d.rotation),
}


def input_field(name: str) -> Field:
    """The field input ops (no operands): the table's "field input" category, and the stored
    rotation that the PCG name `rotation` reads."""
    kind, fn = INPUTS[name]
    return Field(kind, fn, (name.partition(".")[0],))


def per_element(
    node: NodeDef,
    result: ScalarType,
    kinds: Sequence[str | None],
    args: Sequence[Any],
    options: Sequence[object],
    span: Any,
) -> Field:
    """A value node applied to operands of which some are fields: a field computing each element as
    `compute.compute` computes one value."""
    operand_kinds = [str(i.type) if str(i.type) in _DTYPES else None for i in node.inputs]
    if node.variadic:
        operand_kinds = operand_kinds * len(args)
    sources = tuple(sorted({s for a in args if isinstance(a, Field) for s in a.sources}))

    def at(domain: Domain) -> Array:
        columns = []
        for a, k in zip(args, operand_kinds, strict=True):
            kind = a.kind if isinstance(a, Field) else k or _kind_of(a)
            columns.append(_python(values(a, domain, kind), kind))
        out = []
        try:
            for row in zip(*columns, strict=True):
                out.append(compute.compute(node, result, kinds, row, options))
        except compute.UnrepresentableError as err:
            d = compute.diagnostic(err, span)
            raise FieldError(d.message, d) from None
        return np.array(out, dtype=_DTYPES[result.name]).reshape((domain.size, 3) if result.name == "vector" else -1)

    return Field(result.name, at, sources)


def switch(kind: str, condition: Any, on_true: Any, on_false: Any) -> Field:
    """Per element: `on_true` where the condition holds, else `on_false` (Blender's field Switch)."""

    def at(domain: Domain) -> Array:
        c = values(condition, domain, "bool")
        a, b = values(on_true, domain, kind), values(on_false, domain, kind)
        return np.where(c[:, None], a, b) if kind == "vector" else np.where(c, a, b)

    return Field(kind, at)


def _kind_of(v: Any) -> str:
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, tuple):
        return "vector"
    return "int" if isinstance(v, int) else "float"


def _python(column: Array, kind: str) -> list[Any]:
    if kind == "vector":
        return [tuple(r) for r in column.tolist()]
    return list(column.tolist())
