"""Curves, the points an instance goes on, and flat faces to extrude: data in OpenSCAD.

A curve is a list of splines `[points, cyclic]`, computed by the helper library's functions, with
what is statically known of it (`CurveInfo`): enough to refuse a sweep or an extrusion OpenSCAD
cannot make."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from proc3d.backends.openscad.expressions import Expr, ExpressionWriter, inputs, is_const
from proc3d.backends.openscad.refusals import HINTS, UnsupportedError
from proc3d.ir.core import Op, Program
from proc3d.ir.table import NODES
from proc3d.ir.types import GeometryType


@dataclass(frozen=True)
class CurveInfo:
    """What is statically known of a curve value: its spline kinds (segment: a straight two-point
    open spline; ring: a circle about the Z axis; closed: any other cyclic spline; other: an open
    arc, say) and
    whether it lies flat in a plane z = const (every transform on it turns only about Z)."""

    kinds: frozenset[str]
    flat: bool

    def __or__(self, other: CurveInfo) -> CurveInfo:
        return CurveInfo(self.kinds | other.kinds, self.flat and other.flat)


NO_CURVE = CurveInfo(frozenset(), True)
CURVE = GeometryType(frozenset({"curve"}))


def _turns_about_z_only(rotation: Op) -> bool:
    if rotation.is_const:
        r = rotation.value
        return isinstance(r, tuple) and r[0] == 0 and r[1] == 0
    if rotation.name == "vector.scale":
        rotation = inputs(rotation).a
    if rotation.name != "combine_xyz":
        return False
    xyz = inputs(rotation)
    return is_const(xyz.x, 0.0) and is_const(xyz.y, 0.0)


def runs_counter_clockwise(op: Op) -> bool:
    """Does every spline of the curve `op` run counter-clockwise in XY, whatever the parameters? A
    rectangle and a circle do; an arc with a negative or inverted sweep, or a mirror, does not."""
    n, a = op.name, inputs(op)
    if n in ("rectangle", "curve_circle", "empty"):
        return True
    if n == "arc":
        return is_const(a.invert, False) and a.sweep_angle.is_const and float(a.sweep_angle.value) >= 0
    if n in ("fillet", "resample_curve"):
        return runs_counter_clockwise(a.curve)
    if n == "transform":
        s = a.scale.value if a.scale.is_const else None
        return isinstance(s, tuple) and s[0] * s[1] > 0 and runs_counter_clockwise(a.geometry)
    if n == "join":
        return all(runs_counter_clockwise(o) for o in a.geometry)
    if n == "switch":
        return runs_counter_clockwise(a.on_true) and runs_counter_clockwise(a.on_false)
    if n in ("realize", "flip_faces"):
        return runs_counter_clockwise(passed_on(op))
    return False


# Curve primitives written as one call of their helper (proc3d/templates/openscad/helpers.scad),
# with their spline kinds: a spiral and a parabola are open.
CURVE_HELPERS = {
    "spiral": frozenset({"other"}),
    "star": frozenset({"closed"}),
    "quadratic_bezier": frozenset({"other"}),
}


def _flat(op: Op) -> bool:
    """Does the curve primitive lie in a plane z = const whatever its parameters: a star always, a
    spiral without height, a parabola whose three points are constants at one height."""
    a = inputs(op)
    if op.name == "spiral":
        return is_const(a.height, 0.0)
    if op.name == "quadratic_bezier":
        points = (a.start, a.middle, a.end)
        return all(p.is_const for p in points) and len({p.value[2] for p in points}) == 1
    return True


def passed_on(op: Op) -> Op:
    """The geometry that a realize or flip_faces passes on (their inputs have different names)."""
    a = inputs(op)
    geometry: Op = a.mesh if op.name == "flip_faces" else a.geometry
    return geometry


class CurveWriter(ExpressionWriter):
    """Curves, points and flat faces as OpenSCAD lists, on top of the value expressions."""

    def __init__(self, program: Program) -> None:
        super().__init__(program)
        self.curves: dict[Op, tuple[Expr, CurveInfo]] = {}

    def curve(self, op: Op) -> tuple[Expr, CurveInfo]:
        """A curve as a list of splines [points, cyclic], and what is known of it; a named curve is
        a variable of the Hidden section."""
        if op in self.curves:
            return self.curves[op]
        e, info = self._curve(op)
        named = self.program.names.get(op)
        if (named or self.uses[op] > 1) and op.type == CURVE and op.name != "empty":
            name = self.values(named or f"c{self.order.get(op, len(self.var_name))}")
            self.var_name[op], self.var_rhs[op] = name, e.text
            e = Expr(name, True)
        self.curves[op] = (e, info)
        return e, info

    def _curve(self, op: Op) -> tuple[Expr, CurveInfo]:
        n, a = op.name, inputs(op)
        if n == "empty":
            return Expr("[]", True), NO_CURVE
        if n == "rectangle":
            self.use("pcg_rectangle")
            return Expr(f"[pcg_rectangle({self.ranged(op, 'width')}, {self.ranged(op, 'height')})]", True), CurveInfo(
                frozenset({"closed"}), True
            )
        if n == "curve_circle":
            self.use("pcg_ring")
            return Expr(f"[[pcg_ring({self.arg(a.radius)}, {self.ranged(op, 'resolution')}), true]]", True), CurveInfo(
                frozenset({"ring"}), True
            )
        if n == "arc":
            self.use("pcg_arc")
            angles = f"{self.degrees(a.start_angle)}, {self.degrees(a.sweep_angle)}"
            args = f"{self.arg(a.radius)}, {angles}, {self.ranged(op, 'resolution')}, {self.arg(a.connect_center)}"
            center = a.connect_center  # with its centre the arc is closed; a parameter may make either
            shut = (
                {"closed"} if is_const(center, True) else {"other"} if is_const(center, False) else {"closed", "other"}
            )
            return Expr(f"[pcg_arc({args}, {self.arg(a.invert)})]", True), CurveInfo(frozenset(shut), True)
        if n == "curve_line":
            return Expr(f"[[[{self.arg(a.start)}, {self.arg(a.end)}], false]]", True), CurveInfo(
                frozenset({"segment"}), False
            )
        if n in CURVE_HELPERS:
            return self._curve_helper(op)
        if n in ("resample_curve", "trim_curve"):
            inner, info = self.curve(a.curve)
            self.use(f"pcg_{n}")
            rest = [self.ranged(op, "count")] if n == "resample_curve" else [self.arg(a.start), self.arg(a.end)]
            # A resampled circle is a polygon of other points; a trimmed curve is open.
            opened = {"ring": "closed", "segment": "other"} if n == "resample_curve" else {}
            kinds = frozenset(opened.get(k, k) if opened else "other" for k in info.kinds)
            return Expr(f"pcg_{n}({', '.join([inner.text, *rest])})", True), CurveInfo(kinds, info.flat)
        if n == "fillet":
            inner, info = self.curve(a.curve)
            self.use("pcg_fillet_curve")
            args = ", ".join([inner.text, *(self.arg(o) for o in (a.radius, a.count, a.limit_radius))])
            kinds = frozenset("closed" if k == "ring" else k for k in info.kinds)
            fillet = f"pcg_fillet_curve({args})"
            if not self.stays_above(a.count, 1):  # with no segment, Blender leaves the corners as they are
                fillet = f"({self.operand(a.count)} >= 1 ? {fillet} : {inner.text})"
            return Expr(fillet, True), CurveInfo(kinds, info.flat)
        return self._structural(op, self.curve, "curve")

    def _curve_helper(self, op: Op) -> tuple[Expr, CurveInfo]:
        """A curve primitive the helper library computes from the node's inputs, in table order,
        ranged ones clamped as Blender clamps them and angles in degrees."""
        nd, a = NODES[op.name], inputs(op)
        args = [
            self.degrees(getattr(a, i.name))
            if i.angle
            else self.ranged(op, i.name)
            if i.below == "clamp"
            else self.arg(getattr(a, i.name))
            for i in nd.inputs
        ]
        self.use(f"pcg_{op.name}")
        kinds = CURVE_HELPERS[op.name]
        return Expr(f"pcg_{op.name}({', '.join(args)})", True), CurveInfo(kinds, _flat(op))

    def _structural(self, op: Op, part: Callable[[Op], tuple[Expr, CurveInfo]], role: str) -> tuple[Expr, CurveInfo]:
        """transform, join, switch, realize and flip_faces, shared by curves and flat faces."""
        n, a = op.name, inputs(op)
        if n in ("realize", "flip_faces"):
            inner, info = part(passed_on(op))
            if n == "flip_faces" and role == "faces":  # the faces turn over: extrusion goes the other way
                self.use("pcg_reverse_curve")
                return Expr(f"pcg_reverse_curve({inner.text})", True), info
            return inner, info
        if n == "transform":
            inner, info = part(a.geometry)
            self.use("pcg_transform_curve")
            flat = info.flat and _turns_about_z_only(a.rotation)
            kinds = frozenset("closed" if k == "ring" else k for k in info.kinds)
            args = f"{inner.text}, {self.arg(a.translation)}, {self.degrees(a.rotation)}, {self.arg(a.scale)}"
            return Expr(f"pcg_transform_curve({args})", True), CurveInfo(kinds, flat)
        if n == "join":
            parts = [part(o) for o in a.geometry]
            info = NO_CURVE
            for _, i in parts:
                info = info | i
            if len(parts) == 1:
                return parts[0][0], info
            return Expr(f"concat({', '.join(p.text for p, _ in parts)})", True), info
        if n == "switch" and isinstance(op.type, GeometryType):
            (on, i1), (off, i2) = part(a.on_true), part(a.on_false)
            return Expr(f"{self.operand(a.condition)} ? {on.text} : {off.text}", False), i1 | i2
        raise UnsupportedError(op, f"'{n}' as a {role}", HINTS.get(role, ""), role=role)

    def faces(self, op: Op) -> tuple[Expr, CurveInfo]:
        """Flat faces to extrude, as the outlines of their polygons (a curve)."""
        n, a = op.name, inputs(op)
        if n == "fill":
            outline, info = self.curve(a.curve)
            if runs_counter_clockwise(a.curve):
                return outline, info
            self.use("pcg_fill")  # Blender's filled faces look up whichever way the outline runs
            return Expr(f"pcg_fill({outline.text})", True), info
        if n == "grid":
            self.use("pcg_rectangle")
            return Expr(f"[pcg_rectangle({self.arg(a.size_x)}, {self.arg(a.size_y)})]", True), CurveInfo(
                frozenset({"closed"}), True
            )
        if n == "circle":
            if op.attr("fill") == "none":
                return Expr("[]", True), NO_CURVE
            self.use("pcg_ring")
            return Expr(f"[[pcg_ring({self.arg(a.radius)}, {self.arg(a.vertices)}), true]]", True), CurveInfo(
                frozenset({"ring"}), True
            )
        if n == "empty":
            return Expr("[]", True), NO_CURVE
        return self._structural(op, self.faces, "faces")

    def points(self, op: Op) -> str:
        """The points an instance goes on: mesh vertices and curve points."""
        n, a = op.name, inputs(op)
        if isinstance(op.type, GeometryType) and op.type.kinds == frozenset({"curve"}):
            self.use("pcg_points")
            return f"pcg_points({self.curve(op)[0].text})"
        if n == "curve_to_points":  # the points resample_curve places
            self.use("pcg_points", "pcg_resample_curve")
            return f"pcg_points(pcg_resample_curve({self.curve(a.curve)[0].text}, {self.ranged(op, 'count')}))"
        if n == "line":
            self.use("pcg_line_points")
            return f"pcg_line_points({', '.join(self.arg(o) for o in (a.count, a.start, a.offset))})"
        if n == "grid":
            self.use("pcg_grid_points")
            sizes_and_counts = (a.size_x, a.size_y, a.vertices_x, a.vertices_y)
            return f"pcg_grid_points({', '.join(self.arg(o) for o in sizes_and_counts)})"
        if n == "circle":
            self.use("pcg_ring")
            ring = f"pcg_ring({self.arg(a.radius)}, {self.arg(a.vertices)})"
            return f"concat({ring}, [[0, 0, 0]])" if op.attr("fill") == "triangles" else ring
        if n == "empty":
            return "[]"
        if n in ("realize", "flip_faces"):
            return self.points(passed_on(op))
        if n == "transform":
            self.use("pcg_transform_points")
            return (
                f"pcg_transform_points({self.points(a.geometry)}, {self.arg(a.translation)}, "
                f"{self.degrees(a.rotation)}, {self.arg(a.scale)})"
            )
        if n == "join":
            return f"concat({', '.join(self.points(o) for o in a.geometry)})"
        if n == "switch":
            return f"{self.operand(a.condition)} ? {self.points(a.on_true)} : {self.points(a.on_false)}"
        raise UnsupportedError(op, f"the points of '{n}'", HINTS["points"], role="points")
