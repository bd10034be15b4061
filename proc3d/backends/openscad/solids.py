"""Solids as OpenSCAD statements: primitives, booleans, transforms, instancing, extrusions and
sweeps, a module per named part. A node refused here is recorded (`errors`) and the walk goes on,
so every refusal of the program is reported at once (refusals.py)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from proc3d.backends.openscad.copies import CopyWriter
from proc3d.backends.openscad.curves import passed_on, runs_counter_clockwise
from proc3d.backends.openscad.expressions import Expr, inputs, is_const
from proc3d.backends.openscad.names import BUILTIN_MODULES, KEYWORDS, Namer
from proc3d.backends.openscad.refusals import HINTS, UnsupportedError
from proc3d.backends.support import BAKED, baked_mesh
from proc3d.ir.core import Op, Program
from proc3d.ir.table import ONE3, ZERO3
from proc3d.ir.types import GeometryType


@dataclass(frozen=True)
class Stmt:
    """An OpenSCAD statement: `head;` alone, or `head` applied to children (an `if` may have an
    `else`)."""

    head: str
    children: tuple[Stmt, ...] = ()
    orelse: tuple[Stmt, ...] | None = None

    def lines(self, pad: str = "") -> list[str]:
        if not self.children and self.orelse is None:
            return [pad + self.head]
        inner = pad + "    "
        if self.orelse is not None:
            out = [f"{pad}{self.head} {{", *(x for c in self.children for x in c.lines(inner))]
            return [*out, f"{pad}}} else {{", *(x for c in self.orelse for x in c.lines(inner)), f"{pad}}}"]
        if len(self.children) == 1:
            return [pad + self.head, *self.children[0].lines(inner)]
        return [f"{pad}{self.head} {{", *(x for c in self.children for x in c.lines(inner)), f"{pad}}}"]


def wrap(head: str, body: list[Stmt]) -> list[Stmt]:
    return [Stmt(head, tuple(body))] if body else []


class SolidWriter(CopyWriter):
    """The solids of one program: statements, and the modules of its named parts."""

    def __init__(self, program: Program) -> None:
        super().__init__(program)
        self.errors: dict[Op, UnsupportedError] = {}
        self.modules = Namer(KEYWORDS | BUILTIN_MODULES)
        self.module_name: dict[Op, str] = {}
        self.module_body: dict[Op, list[Stmt]] = {}

    def solid(self, op: Op) -> list[Stmt]:
        """OpenSCAD statements for the faces of `op` (curves and loose edges have none)."""
        if op in self.errors:
            return []
        t = op.type
        if not isinstance(t, GeometryType) or not (t.kinds & {"mesh", "instances"}):
            return []
        try:
            name = self.program.names.get(op)
            if name and op is not self.program.output:
                return [Stmt(f"{self.module(op, name)}();")]
            return self._solid(op)
        except UnsupportedError as err:
            if err.role:  # an input that cannot be what this node needs: the node is refused
                err = err.used_by(op)
            self.errors.setdefault(err.op, err)
            return []

    def module(self, op: Op, name: str) -> str:
        if op not in self.module_name:
            self.module_name[op] = self.modules(name)
            self.module_body[op] = []
            self.module_body[op] = self._solid(op)
        return self.module_name[op]

    def _solid(self, op: Op) -> list[Stmt]:
        if op.name == BAKED:  # a node OpenSCAD cannot express, computed at its constant inputs
            return [polyhedron(*baked_mesh(op))]
        n, a = op.name, inputs(op)
        if n in ("empty", "line", "curve_to_mesh") and (n != "curve_to_mesh" or a.profile.name == "empty"):
            return []  # points and loose edges: no faces
        if n in ("realize", "flip_faces"):
            return self.solid(passed_on(op))
        if n in ("merge_by_distance", "subdivide_mesh"):  # the same solid: welded, or split flat
            return self.solid(a.geometry if n == "merge_by_distance" else a.mesh)
        if n == "join":
            return [s for o in a.geometry for s in self.solid(o)]
        if n == "switch":
            on, off = self.solid(a.on_true), self.solid(a.on_false)
            if not on and not off:
                return []
            cond = self.arg(a.condition)
            if not off:
                return wrap(f"if ({cond})", on)
            if not on:
                return wrap(f"if (!({cond}))", off)
            return [Stmt(f"if ({cond})", tuple(on), tuple(off))]
        if n == "transform":
            body = self.solid(a.geometry)
            prefix = self.placement(a.translation, a.rotation, a.scale)
            return wrap(prefix, body) if prefix else body
        if self.written_as_copies(op):  # copies that differ: each drawn by its own matrix
            copies = self.copies(op)
            body = self.solid(inputs(copies.root).instance)
            return wrap(f"for (pcg_m = {copies.matrices}) multmatrix(pcg_m)", body)
        if n == "instance":
            body = self.solid(a.instance)
            if not body:
                return []
            self.use("pcg_instance")
            pts = self.points(a.points)
            return wrap(f"pcg_instance({pts}, {self.degrees(a.rotation)}, {self.arg(a.scale)})", body)
        if n == "mirror":
            self.use("pcg_mirror")
            axis = {"x": "[1, 0, 0]", "y": "[0, 1, 0]", "z": "[0, 0, 1]"}[str(op.attr("axis"))]
            body = self.solid(a.geometry)
            return wrap(f"pcg_mirror({axis})", body)
        if n == "array":
            body = self.solid(a.geometry)
            if a.rotation.is_const and a.rotation.value == ZERO3 and a.scale.is_const and a.scale.value == ONE3:
                self.use("pcg_array")
                return wrap(f"pcg_array({self.arg(a.count)}, {self.arg(a.offset)})", body)
            self.use("pcg_array_turned")
            turned = f"{self.arg(a.count)}, {self.arg(a.offset)}, {self.degrees(a.rotation)}, {self.arg(a.scale)}"
            return wrap(f"pcg_array_turned({turned})", body)
        guard = self.guard(op)
        if guard:
            return wrap(f"if ({guard})", self._primitive(op))
        return self._primitive(op)

    def _primitive(self, op: Op) -> list[Stmt]:
        n, a = op.name, inputs(op)
        if n == "cube":
            if any(o.is_const and o.value == 1 for o in (a.vertices_x, a.vertices_y, a.vertices_z)):
                why = "with one vertex along an axis it is a flat surface, which has no volume"
                raise UnsupportedError(op, why, HINTS["surface"], bakeable=False)
            return [Stmt(f"cube({self.arg(a.size)}, center = true);")]
        if n in ("cylinder", "cone") and op.attr("fill") == "none":
            why = 'with fill="none" it is an open tube, which has no volume'
            raise UnsupportedError(op, why, HINTS["surface"], bakeable=False)
        if n == "cylinder":
            r, h, fn = (self.arg(o) for o in (a.radius, a.depth, a.vertices))
            return [Stmt(f"cylinder(r = {r}, h = {h}, center = true, $fn = {fn});")]
        if n == "cone":
            r1, r2, h, fn = (self.arg(o) for o in (a.radius_bottom, a.radius_top, a.depth, a.vertices))
            return [Stmt(f"cylinder(h = {h}, r1 = {r1}, r2 = {r2}, $fn = {fn});")]  # Blender's cone stands on z = 0
        if n == "uv_sphere":
            self.use("pcg_uv_sphere")
            return [Stmt(f"pcg_uv_sphere({', '.join(self.arg(o) for o in (a.radius, a.segments, a.rings))});")]
        if n == "torus":
            self.use("pcg_torus")
            sizes = ("major_radius", "minor_radius", "major_segments", "minor_segments")
            return [Stmt(f"pcg_torus({', '.join(self.ranged(op, name) for name in sizes)});")]
        if n == "ico_sphere":
            return self.ico_sphere(op)
        if n == "extrude":
            faces, info = self.faces(a.mesh)
            if not info.flat:
                raise UnsupportedError(op, "its faces are not flat in the XY plane", HINTS["flat"], bakeable=False)
            self.use("pcg_extrude")
            return [Stmt(f"pcg_extrude({faces.text}, {self.arg(a.height)});")]
        if n == "boolean":
            keyword = {"union": "union", "difference": "difference", "intersect": "intersection"}
            parts = [self.solid(a.a), self.solid(a.b)]
            children = [s for p in parts for s in (p if len(p) == 1 else wrap("union()", p))]
            return [Stmt(f"{keyword[str(op.attr('operation'))]}()", tuple(children))]
        if n == "curve_to_mesh":
            return self.sweep(op)
        if n == "prism":
            return self.prism(op)
        if n == "convex_hull":
            kinds = a.geometry.type.kinds if isinstance(a.geometry.type, GeometryType) else frozenset()
            if "instances" in kinds:  # Blender's hull leaves instances out; OpenSCAD's would take them in
                why = "Blender's hull leaves its instances out, and OpenSCAD's hull() would take them in"
                raise UnsupportedError(op, why, "realize the instances first: convex_hull(realize(…))")
            body = self.solid(a.geometry)
            if not body:
                why = "it encloses points or curves, and OpenSCAD's hull() takes solids"
                raise UnsupportedError(op, why, HINTS["hull"])
            return [Stmt("hull()", tuple(body))] if len(body) > 1 else wrap("hull()", body)
        if n in ("grid", "circle", "fill"):
            raise UnsupportedError(op, "a flat surface has no volume", HINTS["surface"], bakeable=False)
        if n == "set_position":
            why = "it moves the vertices of a mesh one by one, and OpenSCAD builds solids whole"
            raise UnsupportedError(op, why, HINTS["statement"])
        if n == "delete":  # of instances it is a list of copies (copies.py); of a mesh, elements
            why = f"it deletes a mesh's {op.attr('domain')}s one by one, and OpenSCAD builds solids whole"
            raise UnsupportedError(op, why, HINTS["statement"])
        raise UnsupportedError(op, "OpenSCAD has no statement for it yet", HINTS["statement"])

    def placement(self, t: Op, r: Op, s: Op) -> str:
        parts = []
        if not is_const(t, (0.0, 0.0, 0.0)):
            parts.append(f"translate({self.arg(t)})")
        if not is_const(r, (0.0, 0.0, 0.0)):
            parts.append(f"rotate({self.degrees(r)})")
        if not is_const(s, (1.0, 1.0, 1.0)):
            parts.append(f"scale({self.arg(s)})")
        return " ".join(parts)

    def sweep(self, op: Op) -> list[Stmt]:
        a = inputs(op)
        path, pinfo = self.curve(a.curve)
        profile, qinfo = self.curve(a.profile)
        if not (qinfo.kinds <= {"closed", "ring"} and qinfo.flat):
            raise UnsupportedError(op, "its profile is not a closed flat curve", HINTS["sweep"], bakeable=False)
        if not pinfo.kinds <= {"segment", "ring"}:
            why = "it sweeps along a path other than straight lines and circles"
            raise UnsupportedError(op, why, HINTS["sweep"], bakeable=is_const(a.fill_caps, True))
        if "segment" in pinfo.kinds and not is_const(a.fill_caps, True):
            why = "without fill_caps it is an open tube, which has no volume"
            raise UnsupportedError(op, why, HINTS["surface"], bakeable=False)
        self.use("pcg_sweep")
        return [Stmt(f"pcg_sweep({path.text}, {profile.text});")]

    def prism(self, op: Op) -> list[Stmt]:
        """linear_extrude of the outline: a closed solid by construction, as the prism is."""
        a = inputs(op)
        outline, info = self.curve(a.curve)
        if not info.flat:
            raise UnsupportedError(op, "its outline is not flat in the XY plane", HINTS["flat"], bakeable=False)
        if not runs_counter_clockwise(a.curve):
            self.use("pcg_fill")  # Blender's fill looks up whichever way the outline runs
            outline = Expr(f"pcg_fill({outline.text})", True)
        self.use("pcg_extrude")
        return [Stmt(f"pcg_extrude({outline.text}, {self.arg(a.height)});")]

    def ico_sphere(self, op: Op) -> list[Stmt]:
        a = inputs(op)
        radius: Op = a.radius
        subdivisions: Op = a.subdivisions
        if not subdivisions.is_const:
            raise UnsupportedError(op, "its subdivisions are not a constant", HINTS["ico"])
        from proc3d.geometry.primitives import ico_sphere

        mesh = ico_sphere(1.0, int(subdivisions.value)).mesh  # type: ignore[arg-type]
        assert mesh is not None
        baked = polyhedron(mesh.vertices.tolist(), [f.tolist() for f in mesh.faces])
        return [
            Stmt(f"scale({self.arg(radius)})  // Blender's icosphere at subdivisions {subdivisions.value}", (baked,))
        ]


def polyhedron(vertices: Sequence[Sequence[float]], faces: Sequence[Sequence[int]]) -> Stmt:
    """A mesh as OpenSCAD holds it: a baked icosphere, or a node baked at `unsupported="warn"`."""
    pts = ", ".join("[" + ", ".join(f"{c:.9g}" for c in p) + "]" for p in vertices)
    # Blender's faces are counter-clockwise seen from outside; OpenSCAD wants them clockwise.
    loops = ", ".join("[" + ", ".join(str(i) for i in reversed(f)) + "]" for f in faces)
    return Stmt(f"polyhedron(points = [{pts}], faces = [{loops}]);")
