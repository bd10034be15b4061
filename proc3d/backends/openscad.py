"""Target `openscad`: a parametric OpenSCAD model that opens in the Customizer.

Parameters become Customizer entries (a tab per PCG group, a slider `// [min:step:max]` per
ranged number, a checkbox per bool, the label and description in the comment above); derived
values follow `/* [Hidden] */`, so moving a slider recomputes the whole model. The program maps to
OpenSCAD constructs: a module per named part, `if` for geometry switches, `for` loops for
instancing and arrays (`pcg_instance`, `pcg_array`), `rotate_extrude` for tori and UV spheres,
`linear_extrude` for extruded fills, `multmatrix` + `linear_extrude` for sweeps, and
`union` / `difference` / `intersection` for booleans. Every primitive carries its PCG resolution
as `$fn`, and starts on +X as Blender's do, so OpenSCAD's vertices are Blender's.

Curves are data in OpenSCAD: a list of splines `[points, cyclic]`, computed by functions from
the helper library (`templates/openscad/helpers.scad`) that follow Blender's nodes (the fillet is
Blender's poly fillet, not `offset()`, whose Clipper arithmetic rounds points to a grid and whose
`offset(delta=-r)` collapses a rectangle when the radius reaches half its side).

What OpenSCAD cannot express is refused with PCG340, naming the node: surfaces without volume
(a grid, a filled circle or curve that is not extruded, a cylinder or cone without caps, an open
sweep), extrusions of anything but flat faces, sweeps along anything but straight segments and
circles about Z, and an ico_sphere whose subdivisions are not a constant (with a constant it is
baked into a `polyhedron()` scaled by the radius). A join is a union in OpenSCAD: overlapping
parts merge, as a solid modeller must.

Numbers: Blender computes in float32, OpenSCAD in doubles. The values that feed a floor, ceil,
round, modulo, int or comparison are rounded to float32 (`pcg_f32`) so a step count or a switch
comes out as Blender's (ceil(2.7 / 0.18) is 15 in float32 and 16 in doubles).

Safety: PCG names are identifiers, and any that OpenSCAD reserves, or that a builtin or the
`pcg_` helpers use, get a trailing `_`; labels, descriptions and file names only ever reach
comments, through `templating.comment` (line breaks and control characters escaped, `*/` broken).
Every line reaches the template as `Code`, built here from identifiers, numbers and comments.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from proc3d.backends import Target
from proc3d.backends.templating import TEMPLATES, Code, comment, generated_by, render
from proc3d.diagnostics import Diagnostics, PCGError, Span
from proc3d.ir import ranges
from proc3d.ir.core import Op, ParamSpec, Program, Value
from proc3d.ir.table import NODES
from proc3d.ir.types import VECTOR, GeometryType

# ── names ────────────────────────────────────────────────────────────────────────────────────

KEYWORDS = frozenset(
    [
        "module",
        "function",
        "if",
        "else",
        "for",
        "let",
        "each",
        "assert",
        "echo",
        "include",
        "use",
        "true",
        "false",
        "undef",
        "intersection_for",
    ]
)
CONSTANTS = frozenset({"PI"})
BUILTIN_MODULES = frozenset(
    [
        "cube",
        "sphere",
        "cylinder",
        "polyhedron",
        "square",
        "circle",
        "polygon",
        "text",
        "import",
        "surface",
        "translate",
        "rotate",
        "scale",
        "resize",
        "mirror",
        "multmatrix",
        "color",
        "offset",
        "hull",
        "minkowski",
        "union",
        "difference",
        "intersection",
        "render",
        "children",
        "linear_extrude",
        "rotate_extrude",
        "projection",
        "group",
        "parent_module",
    ]
)


class Namer:
    """Unique OpenSCAD identifiers for one namespace. A PCG name is already an identifier; one that
    OpenSCAD reserves, or that would shadow a builtin or a helper, gets a trailing underscore."""

    def __init__(self, reserved: frozenset[str]) -> None:
        self.reserved = reserved
        self.used: set[str] = set()

    def __call__(self, wanted: str) -> str:
        name = re.sub(r"[^A-Za-z0-9_]", "_", wanted) or "_"
        if name[0].isdigit():
            name = "_" + name
        # No helper name ends in "_", so one appended keeps a name off the helpers' too.
        while name in self.reserved or name in self.used or (name.startswith("pcg_") and not name.endswith("_")):
            name += "_"
        self.used.add(name)
        return name


# ── literals ─────────────────────────────────────────────────────────────────────────────────


def number(v: float | int) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if v == int(v) and abs(v) < 1e15:
        return str(int(v)) if v != 0 or math.copysign(1, v) > 0 else "0"
    return repr(float(v))


def literal(v: Value) -> str:
    if isinstance(v, tuple):
        return "[" + ", ".join(number(c) for c in v) + "]"
    return number(v)


def degrees_literal(v: tuple[float, float, float]) -> str:
    # 12 significant digits: radians(72) converted back reads 72, not 72.00000000000001.
    x, y, z = (float(f"{math.degrees(c):.12g}") for c in v)
    return literal((x, y, z))


def _f32_literal(v: Value) -> str:
    from proc3d.ir.safe_math import f32

    if isinstance(v, tuple):
        return "[" + ", ".join(number(f32(c)) for c in v) + "]"
    return number(f32(v)) if isinstance(v, float) else literal(v)


# ── the helper library ───────────────────────────────────────────────────────────────────────


def _helper_blocks() -> dict[str, tuple[tuple[str, ...], str]]:
    """name -> (dependencies, text), from the `//@ name: deps` markers in helpers.scad."""
    text = (TEMPLATES / "openscad" / "helpers.scad").read_text(encoding="utf-8")
    blocks: dict[str, tuple[tuple[str, ...], str]] = {}
    for chunk in text.split("\n//@ ")[1:]:
        head, _, body = chunk.partition("\n")
        name, _, deps = head.partition(":")
        blocks[name.strip()] = (tuple(deps.split()), body.strip())
    return blocks


HELPERS = _helper_blocks()


def helper_text(names: Iterable[str]) -> str:
    wanted: list[str] = []
    stack = sorted(set(names), reverse=True)
    while stack:
        n = stack.pop()
        if n in wanted:
            continue
        wanted.append(n)
        stack += HELPERS[n][0]
    return "\n\n".join(HELPERS[n][1] for n in sorted(wanted))


# ── expressions ──────────────────────────────────────────────────────────────────────────────

DEG2RAD = math.pi / 180
# Results that jump: their inputs are rounded to float32 as Blender holds them (module docstring).
DISCONTINUOUS = frozenset(
    [
        "math.floor",
        "math.ceil",
        "math.round",
        "math.trunc",
        "math.fract",
        "math.mod",
        "math.sign",
        "int",
        "compare",
        "vector.floor",
        "vector.ceil",
        "vector.fract",
        "vector.mod",
    ]
)
INFIX = {
    "math.add": "+",
    "math.subtract": "-",
    "math.multiply": "*",
    "vector.add": "+",
    "vector.subtract": "-",
    "vector.scale": "*",
    "vector.dot": "*",  # OpenSCAD's vector * vector is the dot product
    "logic.and": "&&",
    "logic.or": "||",
}
CALLS = {
    "math.power": "pcg_pow",
    "math.mod": "pcg_mod",
    "math.min": "min",
    "math.max": "max",
    "math.log": "pcg_log",
    "math.abs": "abs",
    "math.sqrt": "pcg_sqrt",
    "math.exp": "exp",
    "math.sign": "sign",
    "math.floor": "floor",
    "math.ceil": "ceil",
    "math.trunc": "pcg_trunc",
    "math.fract": "pcg_fract",
    "vector.multiply": "pcg_vmul",
    "vector.divide": "pcg_vdiv",
    "vector.mod": "pcg_vmod",
    "vector.min": "pcg_vmin",
    "vector.max": "pcg_vmax",
    "vector.cross": "cross",
    "vector.length": "norm",
    "vector.normalize": "pcg_normalize",
}
COMPONENTWISE = {
    "vector.abs": "abs({})",
    "vector.floor": "floor({})",
    "vector.ceil": "ceil({})",
    "vector.fract": "pcg_fract({})",
}
TRIG = {"sin", "cos", "tan"}
INVERSE_TRIG = {"math.asin": "asin", "math.acos": "acos"}
INT_MODES = {"truncate": "pcg_trunc({})", "round": "floor({} + 0.5)", "floor": "floor({})", "ceil": "ceil({})"}


@dataclass(frozen=True)
class Expr:
    text: str
    atomic: bool  # a name, literal, call or index: needs no parentheses as an operand


class UnsupportedError(Exception):
    """A node the target cannot express; becomes PCG340."""

    def __init__(self, op: Op, what: str, hint: str) -> None:
        super().__init__(what)
        self.op, self.what, self.hint = op, what, hint


@dataclass(frozen=True)
class CurveInfo:
    """What is statically known of a curve value: its spline kinds (segment: a straight two-point
    open spline; ring: a circle about the Z axis; closed: any other cyclic spline; other) and
    whether it lies flat in a plane z = const (every transform on it turns only about Z)."""

    kinds: frozenset[str]
    flat: bool

    def __or__(self, other: CurveInfo) -> CurveInfo:
        return CurveInfo(self.kinds | other.kinds, self.flat and other.flat)


NO_CURVE = CurveInfo(frozenset(), True)
CURVE = GeometryType(frozenset({"curve"}))


def _is_const(op: Op, value: Value) -> bool:
    return op.is_const and op.value == value


def _turns_about_z_only(rotation: Op) -> bool:
    if rotation.is_const:
        r = rotation.value
        return isinstance(r, tuple) and r[0] == 0 and r[1] == 0
    if rotation.name == "vector.scale":
        rotation = rotation.operands[0]
    return rotation.name == "combine_xyz" and all(_is_const(o, 0.0) for o in rotation.operands[:2])


class ScadWriter:
    def __init__(self, program: Program) -> None:
        self.program = program
        self.live = program.live()
        self.order = {op: i for i, op in enumerate(self.live)}
        self.uses = Counter(o for op in self.live for o in op.operands)
        self.helpers: set[str] = set()
        self.errors: dict[Op, UnsupportedError] = {}
        self.values = Namer(KEYWORDS | CONSTANTS)
        self.modules = Namer(KEYWORDS | BUILTIN_MODULES)
        self.param_names = {p.name: self.values(p.name) for p in program.params}
        self.var_name: dict[Op, str] = {}
        self.var_rhs: dict[Op, str] = {}
        self.cache: dict[Op, Expr] = {}
        self.curves: dict[Op, tuple[Expr, CurveInfo]] = {}
        self.module_name: dict[Op, str] = {}
        self.module_body: dict[Op, list[Stmt]] = {}
        self.f32 = self._f32_cone()

    # -- values --------------------------------------------------------------------------------

    def _f32_cone(self) -> set[Op]:
        cone: set[Op] = set()
        stack = [o for op in self.live if op.name in DISCONTINUOUS for o in op.operands]
        while stack:
            op = stack.pop()
            if op in cone or isinstance(op.type, GeometryType) or op.type.name not in ("float", "vector"):
                continue
            cone.add(op)
            stack += op.operands
        return cone

    def use(self, *names: str) -> None:
        self.helpers.update(names)

    def arg(self, op: Op) -> str:
        return self.expr(op).text

    # -- inputs computed outside their range: as Blender treats them (proc3d.ir.ranges) --------

    def ranged(self, op: Op, i: int) -> str:
        """Operand `i` of `op`, clamped where Blender clamps a value computed below its minimum
        (a curve circle's resolution, a rectangle's width). Constants were settled at compile time."""
        nd, operand = NODES[op.name], op.operands[i]
        inp = nd.inputs[i]
        if inp.below != "clamp" or inp.min is None or self.stays_above(operand, inp.min):
            return self.arg(operand)
        return f"max({self.arg(operand)}, {number(inp.min)})"

    def stays_above(self, operand: Op, low: float) -> bool:
        """Can `operand` never fall below `low`: a constant, or a parameter whose range says so."""
        if operand.is_const:
            return True
        spec = self.program.param(str(operand.attr("name"))) if operand.name == "param" else None
        return spec is not None and spec.min is not None and spec.min >= low

    def guard(self, op: Op) -> str:
        """The condition for a primitive to make anything: Blender makes nothing when a count
        computed at run time falls below its minimum (a cylinder with fewer than 3 vertices)."""
        nd = NODES.get(op.name)
        if nd is None:
            return ""
        conds = []
        for i in ranges.ranged_inputs(nd, dict(op.attrs)):
            inp, operand = nd.inputs[i], op.operands[i]
            if inp.below != "empty" or inp.min is None:
                continue
            # One vertex along an axis makes Blender's cube flat: a surface, which no solid shows.
            low = 2 if op.name == "cube" else inp.min
            if not self.stays_above(operand, low):
                conds.append(f"{self.operand(operand)} >= {number(low)}")
        return " && ".join(conds)

    def operand(self, op: Op) -> str:
        e = self.expr(op)
        return e.text if e.atomic else f"({e.text})"

    def expr(self, op: Op) -> Expr:
        if op in self.cache:
            return self.cache[op]
        e = self._expr(op)
        if op in self.f32 and not op.is_const:
            fn = "pcg_f32v" if op.type == VECTOR else "pcg_f32"
            self.use(fn)
            e = Expr(f"{fn}({e.text})", True)
        if op.name not in ("const", "param") and (op in self.program.names or self.uses[op] > 1):
            name = self.values(self.program.names.get(op) or f"v{self.order.get(op, len(self.var_name))}")
            self.var_name[op], self.var_rhs[op] = name, e.text
            e = Expr(name, True)
        self.cache[op] = e
        return e

    def _expr(self, op: Op) -> Expr:
        n, a = op.name, op.operands
        if op.is_const:
            return Expr(_f32_literal(op.value) if op in self.f32 else literal(op.value), True)
        if n == "param":
            return Expr(self.param_names[str(op.attr("name"))], True)
        if n == "math.multiply" and a[1].is_const and a[1].value == -1:  # how `-x` lowers
            return Expr(f"-{self.operand(a[0])}", False)
        if n in INFIX:
            return Expr(f"{self.operand(a[0])} {INFIX[n]} {self.operand(a[1])}", False)
        if n == "math.divide":
            if a[1].is_const and a[1].value != 0:
                return Expr(f"{self.operand(a[0])} / {self.operand(a[1])}", False)
            self.use("pcg_div")
            return self.call("pcg_div", a)
        if n in CALLS:
            name = CALLS[n]
            if name.startswith("pcg_"):
                self.use(name)
            return self.call(name, a)
        if n == "math.round":
            return Expr(f"floor({self.operand(a[0])} + 0.5)", True)
        family, _, fn = n.partition(".")
        if fn in TRIG and family == "math":
            return Expr(f"{fn}({self.degrees(a[0])})", True)
        if fn in TRIG and family == "vector":
            return Expr(f"[for (pcg_c = {self.arg(a[0])}) {fn}(pcg_c * 180 / PI)]", True)
        if n in COMPONENTWISE:
            if "pcg_fract" in COMPONENTWISE[n]:
                self.use("pcg_fract")
            return Expr(f"[for (pcg_c = {self.arg(a[0])}) {COMPONENTWISE[n].format('pcg_c')}]", True)
        if n in INVERSE_TRIG:
            return Expr(f"{INVERSE_TRIG[n]}(max(-1, min(1, {self.arg(a[0])}))) * PI / 180", False)
        if n == "math.atan":
            return Expr(f"atan({self.arg(a[0])}) * PI / 180", False)
        if n == "math.atan2":
            return Expr(f"atan2({self.arg(a[0])}, {self.arg(a[1])}) * PI / 180", False)
        if n == "math.radians":
            return Expr(f"{self.operand(a[0])} * PI / 180", False)
        if n == "math.degrees":
            return Expr(f"{self.operand(a[0])} * 180 / PI", False)
        if n == "vector.distance":
            return Expr(f"norm({self.operand(a[0])} - {self.operand(a[1])})", True)
        if n == "compare":
            operation = str(op.attr("operation"))
            x, y = self.operand(a[0]), self.operand(a[1])
            if operation in ("==", "!="):  # Blender's epsilon of 0.001
                return Expr(f"abs({x} - {y}) {'<=' if operation == '==' else '>'} 0.001", False)
            return Expr(f"{x} {operation} {y}", False)
        if n == "logic.not":
            return Expr(f"!{self.operand(a[0])}", True)
        if n == "map_range":
            self.use("pcg_map_range")
            args = ", ".join([*(self.arg(o) for o in a), "true" if op.attr("clamp") else "false"])
            return Expr(f"pcg_map_range({args})", True)
        if n == "clamp":
            return Expr(f"min(max({self.arg(a[0])}, {self.arg(a[1])}), {self.arg(a[2])})", True)
        if n in ("lerp", "vector.lerp"):
            x, y = self.operand(a[0]), self.operand(a[1])
            return Expr(f"{x} + ({y} - {x}) * min(max({self.arg(a[2])}, 0), 1)", False)
        if n == "int":
            mode = INT_MODES[str(op.attr("mode"))]
            if "pcg_trunc" in mode:
                self.use("pcg_trunc")
            return Expr(mode.format(self.arg(a[0])), True)
        if n == "combine_xyz":
            return Expr("[" + ", ".join(self.arg(o) for o in a) + "]", True)
        if n == "separate_xyz":
            return Expr(f"{self.operand(a[0])}[{'xyz'.index(str(op.attr('axis')))}]", True)
        if n == "switch":
            return Expr(f"{self.operand(a[0])} ? {self.operand(a[1])} : {self.operand(a[2])}", False)
        raise UnsupportedError(op, f"'{n}'", "no OpenSCAD expression for this node yet")

    def call(self, name: str, operands: Iterable[Op]) -> Expr:
        return Expr(f"{name}({', '.join(self.arg(o) for o in operands)})", True)

    def degrees(self, op: Op) -> str:
        """An angle (or Euler vector) in radians, written in degrees for OpenSCAD."""
        if op.is_const:
            v = op.value
            return degrees_literal(v) if isinstance(v, tuple) else number(float(f"{math.degrees(float(v)):.12g}"))
        if op.name == "math.radians":
            return self.arg(op.operands[0])
        if op.name == "vector.scale" and op.operands[1].is_const and op.operands[1].value == DEG2RAD:
            return self.arg(op.operands[0])
        return f"{self.operand(op)} * 180 / PI"

    # -- curves, points and flat faces: data in OpenSCAD ----------------------------------------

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
        n, a = op.name, op.operands
        if n == "empty":
            return Expr("[]", True), NO_CURVE
        if n == "rectangle":
            self.use("pcg_rectangle")
            return Expr(f"[pcg_rectangle({self.ranged(op, 0)}, {self.ranged(op, 1)})]", True), CurveInfo(
                frozenset({"closed"}), True
            )
        if n == "curve_circle":
            self.use("pcg_ring")
            return Expr(f"[[pcg_ring({self.arg(a[0])}, {self.ranged(op, 1)}), true]]", True), CurveInfo(
                frozenset({"ring"}), True
            )
        if n == "curve_line":
            return Expr(f"[[[{self.arg(a[0])}, {self.arg(a[1])}], false]]", True), CurveInfo(
                frozenset({"segment"}), False
            )
        if n == "fillet":
            inner, info = self.curve(a[0])
            self.use("pcg_fillet_curve")
            args = ", ".join([inner.text, *(self.arg(o) for o in a[1:])])
            kinds = frozenset("closed" if k == "ring" else k for k in info.kinds)
            fillet = f"pcg_fillet_curve({args})"
            if not self.stays_above(a[2], 1):  # with no segment, Blender leaves the corners as they are
                fillet = f"({self.operand(a[2])} >= 1 ? {fillet} : {inner.text})"
            return Expr(fillet, True), CurveInfo(kinds, info.flat)
        return self._structural(op, self.curve, "curve")

    def _structural(self, op: Op, part: Callable[[Op], tuple[Expr, CurveInfo]], role: str) -> tuple[Expr, CurveInfo]:
        """transform, join, switch, realize and flip_faces, shared by curves and flat faces."""
        n, a = op.name, op.operands
        if n in ("realize", "flip_faces"):
            inner, info = part(a[0])
            if n == "flip_faces" and role == "faces":  # the faces turn over: extrusion goes the other way
                self.use("pcg_reverse_curve")
                return Expr(f"pcg_reverse_curve({inner.text})", True), info
            return inner, info
        if n == "transform":
            inner, info = part(a[0])
            self.use("pcg_transform_curve")
            flat = info.flat and _turns_about_z_only(a[2])
            kinds = frozenset("closed" if k == "ring" else k for k in info.kinds)
            args = f"{inner.text}, {self.arg(a[1])}, {self.degrees(a[2])}, {self.arg(a[3])}"
            return Expr(f"pcg_transform_curve({args})", True), CurveInfo(kinds, flat)
        if n == "join":
            parts = [part(o) for o in a]
            info = NO_CURVE
            for _, i in parts:
                info = info | i
            if len(parts) == 1:
                return parts[0][0], info
            return Expr(f"concat({', '.join(p.text for p, _ in parts)})", True), info
        if n == "switch" and isinstance(op.type, GeometryType):
            (on, i1), (off, i2) = part(a[1]), part(a[2])
            return Expr(f"{self.operand(a[0])} ? {on.text} : {off.text}", False), i1 | i2
        raise UnsupportedError(op, f"'{n}' as a {role}", _HINTS.get(role, ""))

    def faces(self, op: Op) -> tuple[Expr, CurveInfo]:
        """Flat faces to extrude, as the outlines of their polygons (a curve)."""
        n, a = op.name, op.operands
        if n == "fill":
            return self.curve(a[0])
        if n == "grid":
            self.use("pcg_rectangle")
            return Expr(f"[pcg_rectangle({self.arg(a[0])}, {self.arg(a[1])})]", True), CurveInfo(
                frozenset({"closed"}), True
            )
        if n == "circle":
            if op.attr("fill") == "none":
                return Expr("[]", True), NO_CURVE
            self.use("pcg_ring")
            return Expr(f"[[pcg_ring({self.arg(a[0])}, {self.arg(a[1])}), true]]", True), CurveInfo(
                frozenset({"ring"}), True
            )
        if n == "empty":
            return Expr("[]", True), NO_CURVE
        return self._structural(op, self.faces, "faces")

    def points(self, op: Op) -> str:
        """The points an instance goes on: mesh vertices and curve points."""
        n, a = op.name, op.operands
        if isinstance(op.type, GeometryType) and op.type.kinds == frozenset({"curve"}):
            self.use("pcg_points")
            return f"pcg_points({self.curve(op)[0].text})"
        if n == "line":
            self.use("pcg_line_points")
            return f"pcg_line_points({', '.join(self.arg(o) for o in a)})"
        if n == "grid":
            self.use("pcg_grid_points")
            return f"pcg_grid_points({', '.join(self.arg(o) for o in a)})"
        if n == "circle":
            self.use("pcg_ring")
            ring = f"pcg_ring({self.arg(a[0])}, {self.arg(a[1])})"
            return f"concat({ring}, [[0, 0, 0]])" if op.attr("fill") == "triangles" else ring
        if n == "empty":
            return "[]"
        if n in ("realize", "flip_faces"):
            return self.points(a[0])
        if n == "transform":
            self.use("pcg_transform_points")
            return (
                f"pcg_transform_points({self.points(a[0])}, {self.arg(a[1])}, {self.degrees(a[2])}, {self.arg(a[3])})"
            )
        if n == "join":
            return f"concat({', '.join(self.points(o) for o in a)})"
        if n == "switch":
            return f"{self.operand(a[0])} ? {self.points(a[1])} : {self.points(a[2])}"
        raise UnsupportedError(op, f"the points of '{n}' for instancing", _HINTS["points"])

    # -- solids -----------------------------------------------------------------------------------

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
            self.errors.setdefault(err.op, err)
            return []

    def module(self, op: Op, name: str) -> str:
        if op not in self.module_name:
            self.module_name[op] = self.modules(name)
            self.module_body[op] = []
            self.module_body[op] = self._solid(op)
        return self.module_name[op]

    def _solid(self, op: Op) -> list[Stmt]:
        n, a = op.name, op.operands
        if n in ("empty", "line", "curve_to_mesh") and (n != "curve_to_mesh" or a[1].name == "empty"):
            return []  # points and loose edges: no faces
        if n in ("realize", "flip_faces"):
            return self.solid(a[0])
        if n == "join":
            return [s for o in a for s in self.solid(o)]
        if n == "switch":
            on, off = self.solid(a[1]), self.solid(a[2])
            if not on and not off:
                return []
            cond = self.arg(a[0])
            if not off:
                return wrap(f"if ({cond})", on)
            if not on:
                return wrap(f"if (!({cond}))", off)
            return [Stmt(f"if ({cond})", tuple(on), tuple(off))]
        if n == "transform":
            body = self.solid(a[0])
            prefix = self.placement(a[1], a[2], a[3])
            return wrap(prefix, body) if prefix else body
        if n == "instance":
            body = self.solid(a[1])
            if not body:
                return []
            self.use("pcg_instance")
            pts = self.points(a[0])
            return wrap(f"pcg_instance({pts}, {self.degrees(a[2])}, {self.arg(a[3])})", body)
        if n == "mirror":
            self.use("pcg_mirror")
            axis = {"x": "[1, 0, 0]", "y": "[0, 1, 0]", "z": "[0, 0, 1]"}[str(op.attr("axis"))]
            body = self.solid(a[0])
            return wrap(f"pcg_mirror({axis})", body)
        if n == "array":
            self.use("pcg_array")
            body = self.solid(a[0])
            return wrap(f"pcg_array({self.arg(a[1])}, {self.arg(a[2])})", body)
        guard = self.guard(op)
        if guard:
            return wrap(f"if ({guard})", self._primitive(op))
        return self._primitive(op)

    def _primitive(self, op: Op) -> list[Stmt]:
        n, a = op.name, op.operands
        if n == "cube":
            if any(o.is_const and o.value == 1 for o in a[1:]):
                raise UnsupportedError(op, "'cube' with one vertex along an axis: a flat surface", _HINTS["surface"])
            return [Stmt(f"cube({self.arg(a[0])}, center = true);")]
        if n in ("cylinder", "cone") and op.attr("fill") == "none":
            raise UnsupportedError(op, f"'{n}' with fill=\"none\": an open tube has no volume", _HINTS["surface"])
        if n == "cylinder":
            r, h, fn = (self.arg(o) for o in a[:3])
            return [Stmt(f"cylinder(r = {r}, h = {h}, center = true, $fn = {fn});")]
        if n == "cone":
            r1, r2, h, fn = (self.arg(o) for o in a[:4])
            return [Stmt(f"cylinder(h = {h}, r1 = {r1}, r2 = {r2}, $fn = {fn});")]  # Blender's cone stands on z = 0
        if n == "uv_sphere":
            self.use("pcg_uv_sphere")
            return [Stmt(f"pcg_uv_sphere({', '.join(self.arg(o) for o in a)});")]
        if n == "torus":
            self.use("pcg_torus")
            return [Stmt(f"pcg_torus({', '.join(self.ranged(op, i) for i in range(len(a)))});")]
        if n == "ico_sphere":
            return self.ico_sphere(op)
        if n == "extrude":
            faces, info = self.faces(a[0])
            if not info.flat:
                raise UnsupportedError(op, "'extrude' of faces that are not flat in the XY plane", _HINTS["flat"])
            self.use("pcg_extrude")
            return [Stmt(f"pcg_extrude({faces.text}, {self.arg(a[1])});")]
        if n == "boolean":
            keyword = {"union": "union", "difference": "difference", "intersect": "intersection"}
            parts = [self.solid(a[0]), self.solid(a[1])]
            children = [s for p in parts for s in (p if len(p) == 1 else wrap("union()", p))]
            return [Stmt(f"{keyword[str(op.attr('operation'))]}()", tuple(children))]
        if n == "curve_to_mesh":
            return self.sweep(op)
        if n in ("grid", "circle", "fill"):
            raise UnsupportedError(op, f"'{n}': a flat surface has no volume", _HINTS["surface"])
        raise UnsupportedError(op, f"'{n}'", "")

    def placement(self, t: Op, r: Op, s: Op) -> str:
        parts = []
        if not _is_const(t, (0.0, 0.0, 0.0)):
            parts.append(f"translate({self.arg(t)})")
        if not _is_const(r, (0.0, 0.0, 0.0)):
            parts.append(f"rotate({self.degrees(r)})")
        if not _is_const(s, (1.0, 1.0, 1.0)):
            parts.append(f"scale({self.arg(s)})")
        return " ".join(parts)

    def sweep(self, op: Op) -> list[Stmt]:
        path_op, profile_op, caps = op.operands
        path, pinfo = self.curve(path_op)
        profile, qinfo = self.curve(profile_op)
        if not (qinfo.kinds <= {"closed", "ring"} and qinfo.flat):
            raise UnsupportedError(op, "'curve_to_mesh' with a profile that is not closed and flat", _HINTS["sweep"])
        if not pinfo.kinds <= {"segment", "ring"}:
            raise UnsupportedError(
                op, "'curve_to_mesh' along a path other than straight lines and circles", _HINTS["sweep"]
            )
        if "segment" in pinfo.kinds and not _is_const(caps, True):
            raise UnsupportedError(
                op, "'curve_to_mesh' without fill_caps: an open tube has no volume", _HINTS["surface"]
            )
        self.use("pcg_sweep")
        return [Stmt(f"pcg_sweep({path.text}, {profile.text});")]

    def ico_sphere(self, op: Op) -> list[Stmt]:
        radius, subdivisions = op.operands
        if not subdivisions.is_const:
            raise UnsupportedError(op, "'ico_sphere' whose subdivisions are not a constant", _HINTS["ico"])
        from proc3d.geometry.primitives import ico_sphere

        mesh = ico_sphere(1.0, int(subdivisions.value)).mesh  # type: ignore[arg-type]
        assert mesh is not None
        pts = ", ".join("[" + ", ".join(f"{c:.9g}" for c in p) + "]" for p in mesh.vertices.tolist())
        faces, start = [], 0
        for size in mesh.face_sizes.tolist():  # OpenSCAD wants faces clockwise seen from outside
            faces.append("[" + ", ".join(str(i) for i in reversed(mesh.corners[start : start + size].tolist())) + "]")
            start += size
        baked = Stmt(f"polyhedron(points = [{pts}], faces = [{', '.join(faces)}]);")
        return [
            Stmt(f"scale({self.arg(radius)})  // Blender's icosphere at subdivisions {subdivisions.value}", (baked,))
        ]


_HINTS = {
    "surface": "OpenSCAD models are solids: give the surface a thickness (extrude it, fill the caps)",
    "flat": "extrude faces that lie in the XY plane, and turn them in place afterwards",
    "sweep": "sweep a closed flat profile along curve_line segments or a curve_circle",
    "points": "instance on a line, grid, circle, curve, or a transform or join of those",
    "curve": "a curve here must be built from rectangle, curve_circle, curve_line and fillet",
    "faces": "extrude fills of curves, grids and filled circles",
    "ico": "write the subdivisions as a number; OpenSCAD bakes the icosphere into a polyhedron",
}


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


# ── the Customizer ───────────────────────────────────────────────────────────────────────────


def step(spec: ParamSpec) -> str:
    """A slider step that lands on the default and both ends: a power of ten near 1/100 of the range."""
    if spec.type.name == "int":
        return "1"
    assert spec.min is not None and spec.max is not None
    span = float(spec.max) - float(spec.min)
    # A span so small that a hundredth of it underflows (a bound of 5e-324) has no useful step.
    s = 10.0 ** math.floor(math.log10(span / 100)) if span / 100 > 1e-300 else 0.01
    values = [float(spec.min), float(spec.max)]
    values += list(spec.default) if isinstance(spec.default, tuple) else [float(spec.default)]
    while s > 1e-6 and any(abs(v / s - round(v / s)) > 1e-6 for v in values):
        s /= 10
    return number(float(f"{s:.0e}"))


def customizer(program: Program, names: dict[str, str]) -> list[str]:
    groups: dict[str, list[ParamSpec]] = {}
    for p in program.params:
        groups.setdefault(p.group or "", []).append(p)
    lines: list[str] = []
    for group, params in groups.items():
        title = comment(group.replace("_", " ").capitalize()) if group else "Parameters"  # in /* */
        lines += [f"/* [{title}] */", ""]
        for p in params:
            about = p.display_label + (f": {p.description}" if p.description else "")
            line = f"{names[p.name]} = {literal(p.default)};"
            if p.min is not None and p.max is not None and p.type.name != "bool":
                line += f" // [{number(p.min)}:{step(p)}:{number(p.max)}]"
            lines += [f"// {comment(about)}", line, ""]
    return lines


def emit(program: Program) -> str:
    e = ScadWriter(program)
    main = e.modules(program.name or "model")
    body = e.solid(program.output)
    if e.errors:
        d = Diagnostics(program.source)
        for op, err in sorted(e.errors.items(), key=lambda kv: e.order.get(kv[0], 0)):
            d.error("PCG340", f"target openscad cannot express {err.what}", _span(program, op), err.hint or None)
        raise PCGError(d.sorted(), program.source)
    defs = [f"{e.var_name[op]} = {e.var_rhs[op]};" for op in sorted(e.var_name, key=lambda o: e.order.get(o, -1))]
    modules = [(main, body)] + [(e.module_name[op], e.module_body[op]) for op in e.module_name]
    modules_text = [(name, [Code(line) for st in stmts for line in st.lines()]) for name, stmts in modules]
    return render(
        "openscad/model.scad.j2",
        title=f"{program.name}: generated by {generated_by(program)}",
        customizer=[Code(line) for line in customizer(program, e.param_names)],
        hidden=[Code(line) for line in defs],
        main=main,
        modules=modules_text,
        helpers=Code(helper_text(e.helpers)),
    )


def _span(program: Program, op: Op) -> Span | None:
    # Ops made by lowering carry no span of their own: take the nearest written one below.
    stack, seen = [op], set()
    while stack:
        o = stack.pop()
        if o in program.spans:
            return program.spans[o]
        if o not in seen:
            seen.add(o)
            stack += o.operands
    return program.spans.get(program.output)


TARGET = Target(
    name="openscad",
    description="OpenSCAD model (.scad) for the Customizer: parametric, a module per named part",
    extension=".scad",
    baked=False,
    native=frozenset({"torus", "mirror", "array"}),
    emit=emit,
    sliders=True,
)
