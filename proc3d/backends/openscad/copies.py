"""Instances as OpenSCAD data: a list of 4×4 matrices, one per copy in Blender's order, built with
`for` over the copies' index, so that what varies per copy (a field: the index, a position, a random
value) is an expression evaluated in that loop. `realize` draws each copy with `multmatrix`.

A chain of instance nodes (instance, then translate/rotate/scale_instances or a delete of
instances) is one list per node, each computed from the one before, as Blender's nodes change the
transforms one after another. A chain starts at one `instance` node, whose instanced geometry is the
body every copy draws; instances joined from several sources have no such body and are refused."""

from __future__ import annotations

from dataclasses import dataclass

from proc3d.backends.openscad.curves import CurveWriter
from proc3d.backends.openscad.expressions import Scope, inputs, is_const
from proc3d.backends.openscad.refusals import HINTS, UnsupportedError
from proc3d.ir.core import Op, Program
from proc3d.ir.types import GeometryType, is_field

INSTANCE_NODES = frozenset({"translate_instances", "rotate_instances", "scale_instances"})
ON_POINTS = Scope("pcg_i", "pcg_p", "a point")
ON_COPIES = Scope("pcg_i", "pcg_origin(pcg_x)", "an instance")
SOURCES = "instance on one line, grid, circle or curve, then change the copies one node after another"
MIXED = "instance on the mesh and the curve apart, and join the two"


@dataclass(frozen=True)
class Copies:
    """The matrices of a chain's copies (an expression) and the `instance` node whose instanced
    geometry each copy draws."""

    matrices: str
    root: Op


def only_instances(op: Op) -> bool:
    return isinstance(op.type, GeometryType) and op.type.kinds == frozenset({"instances"})


class CopyWriter(CurveWriter):
    """The copies of instance chains, as matrix lists."""

    def __init__(self, program: Program) -> None:
        super().__init__(program)
        self.copy_lists: dict[Op, Copies] = {}

    def written_as_copies(self, op: Op) -> bool:
        """Is `op` drawn from a matrix list rather than by `pcg_instance`: a node that changes
        copies, or an instance with a value per copy or a selection that is not always true."""
        n, a = op.name, inputs(op)
        if n in INSTANCE_NODES or (n == "delete" and op.attr("domain") == "instance"):
            return True
        if n != "instance":
            return False
        return not is_const(a.selection, True) or is_field(a.rotation.type) or is_field(a.scale.type)

    def copies(self, op: Op) -> Copies:
        if op in self.copy_lists:
            return self.copy_lists[op]
        made = self._copies(op)
        name = self.program.names.get(op)
        if name or self.uses[op] > 1:  # computed once, in the Hidden section
            var = self.values(f"{name or 'copies'}_copies")
            self.var_name[op], self.var_rhs[op] = var, made.matrices
            made = Copies(var, made.root)
        self.copy_lists[op] = made
        return made

    def _copies(self, op: Op) -> Copies:
        n, a = op.name, inputs(op)
        if n == "instance":
            return Copies(self._on_points(op), op)
        if not only_instances(op):
            why = "its copies are joined with other geometry, which this writer keeps apart only when realized"
            raise UnsupportedError(op, why, SOURCES)
        if n == "delete" and op.attr("domain") == "instance":
            inner = self.copies(a.geometry)
            with self.evaluating_in(ON_COPIES, op):
                gone = self.arg(a.selection)
            return Copies(self._each(inner.matrices, f"if (!({gone})) pcg_x"), inner.root)
        if n in INSTANCE_NODES:
            inner = self.copies(a.instances)
            with self.evaluating_in(ON_COPIES, op):
                changed = self._changed(op)
                keep = None if is_const(a.selection, True) else self.arg(a.selection)
            body = changed if keep is None else f"({keep}) ? {changed} : pcg_x"
            return Copies(self._each(inner.matrices, body), inner.root)
        if n == "transform":
            inner = self.copies(a.geometry)
            self.use("pcg_trs")
            moved = f"pcg_trs({self.arg(a.translation)}, {self.degrees(a.rotation)}, {self.arg(a.scale)})"
            return Copies(f"[for (pcg_x = {inner.matrices}) {moved} * pcg_x]", inner.root)
        raise UnsupportedError(op, f"'{n}' as copies", HINTS["copies"], role="copies")

    def _on_points(self, op: Op) -> str:
        """Instance on Points: a transform per selected point, its fields evaluated on the points."""
        a = inputs(op)
        kinds = a.points.type.kinds if isinstance(a.points.type, GeometryType) else frozenset()
        if {"mesh", "curve"} <= kinds:
            why = "its points are mesh vertices and curve points, whose indices Blender counts apart"
            raise UnsupportedError(op, why, MIXED)
        points = self.points(a.points)
        self.use("pcg_trs")
        with self.evaluating_in(ON_POINTS, op):
            keep = None if is_const(a.selection, True) else self.arg(a.selection)
            placed = f"pcg_trs(pcg_p, {self.degrees(a.rotation)}, {self.arg(a.scale)})"
        each = f"let(pcg_p = pcg_at[pcg_i]) {placed if keep is None else f'if ({keep}) {placed}'}"
        return f"let(pcg_at = {points}) [for (pcg_i = [0 : 1 : len(pcg_at) - 1]) {each}]"

    def _each(self, matrices: str, body: str) -> str:
        self.use("pcg_origin")
        return f"let(pcg_in = {matrices}) [for (pcg_i = [0 : 1 : len(pcg_in) - 1]) let(pcg_x = pcg_in[pcg_i]) {body}]"

    def _changed(self, op: Op) -> str:
        """One copy's new transform (`pcg_x` is the old): the node's change, in the copy's own frame
        (M·X) when local, else in the world's (X·M), as operations.change_instances applies it."""
        n, a = op.name, inputs(op)
        if n == "rotate_instances":
            self.use("pcg_rotate_copy")
            args = (self.degrees(a.rotation), self.arg(a.pivot), self.arg(a.local_space))
            return f"pcg_rotate_copy(pcg_x, {', '.join(args)})"
        if n == "translate_instances":
            self.use("pcg_affine")
            x = f"pcg_affine([[1, 0, 0], [0, 1, 0], [0, 0, 1]], {self.arg(a.translation)})"
        else:
            self.use("pcg_about")
            s = self.operand(a.scale)
            x = f"pcg_about({self.arg(a.center)}, [[{s}[0], 0, 0], [0, {s}[1], 0], [0, 0, {s}[2]]])"
        if is_const(a.local_space, True):
            return f"pcg_x * {x}"
        if is_const(a.local_space, False):
            return f"{x} * pcg_x"
        return f"{self.operand(a.local_space)} ? pcg_x * {x} : {x} * pcg_x"
