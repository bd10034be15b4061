"""Value nodes (numbers, vectors, booleans) as OpenSCAD expressions.

A value used more than once, or named in the program, becomes a variable of the Hidden section
(`var_name`, `var_rhs`); the inputs of a result that jumps (a floor, a comparison) are rounded to
float32 as Blender holds them (the package docstring).

A field (a value per element) has an expression only inside the `for` over the elements that
evaluates it (copies.py): a `Scope` names that loop's index and position, and a field's expression
is written afresh in each scope, never hoisted. Random values are Blender's hash computed by the
helpers (`pcg_hash`, in uint32 arithmetic without bitwise operators), so a seed stays a slider."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import cast

from proc3d import literals
from proc3d.backends.openscad.names import CONSTANTS, KEYWORDS, Namer
from proc3d.backends.openscad.refusals import UnsupportedError
from proc3d.ir import ranges
from proc3d.ir.core import Op, Program, Value
from proc3d.ir.schema import Bound
from proc3d.ir.table import NODES
from proc3d.ir.types import VECTOR, GeometryType, is_field, single

# ── literals ─────────────────────────────────────────────────────────────────────────────────


def degrees_literal(v: tuple[float, float, float]) -> str:
    # 12 significant digits: radians(72) converted back reads 72, not 72.00000000000001.
    x, y, z = (float(f"{math.degrees(c):.12g}") for c in v)
    return literals.openscad((x, y, z))


def _f32_literal(v: Value) -> str:
    """A constant as Blender holds it, in float32."""
    from proc3d.ir.safe_math import f32, f32x3

    if isinstance(v, tuple):
        return literals.openscad(f32x3(v))
    return literals.openscad(f32(v) if isinstance(v, float) else v)


# ── expressions ──────────────────────────────────────────────────────────────────────────────

DEG2RAD = math.pi / 180
# Results that jump: their inputs are rounded to float32 as Blender holds them (the package docstring).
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
# Nodes written by one template, and whether the result is atomic: `{x}` is input x as an operand
# (in parentheses when it is not atomic), `{arg_x}` as a function argument.
TEMPLATES: dict[str, tuple[str, bool]] = {
    "vector.scale": ("{a} * {s}", False),
    "math.round": ("floor({a} + 0.5)", True),
    "math.atan": ("atan({arg_a}) * PI / 180", False),
    "math.atan2": ("atan2({arg_a}, {arg_b}) * PI / 180", False),
    "math.radians": ("{a} * PI / 180", False),
    "math.degrees": ("{a} * 180 / PI", False),
    "vector.distance": ("norm({a} - {b})", True),
    "logic.not": ("!{a}", True),
}
NO_EXPRESSION = "no OpenSCAD expression for this node yet"
FIELD = (
    "OpenSCAD evaluates fields on the copies of instance, translate/rotate/scale_instances and "
    'delete(domain="instance"); elsewhere give one value, or bake with --unsupported warn where the inputs '
    "are constant"
)
ROTATION = "turn the copies with align_rotation, or compile this part for Blender"
NORMAL = "compute the direction from position (align_rotation(position) faces copies outward on a circle)"
INT_MODES = {"truncate": "pcg_trunc({})", "round": "floor({} + 0.5)", "floor": "floor({})", "ceil": "ceil({})"}


@dataclass(frozen=True)
class Scope:
    """The loop a field is evaluated in: its element's index and position, and what the elements
    are (for a refusal's message)."""

    index: str
    position: str
    elements: str


RANDOM = {
    "random_value": "pcg_random_float",
    "random_value.vector": "pcg_random_vector",
    "random_bool": "pcg_random_bool",
}
AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class Expr:
    text: str
    atomic: bool  # a name, literal, call or index: needs no parentheses as an operand


def is_const(op: Op, value: Value) -> bool:
    return op.is_const and op.value == value


NO_INPUTS = cast(Bound, ())  # what a builtin binds: it has no operands


def inputs(op: Op) -> Bound:
    """The operands of `op` by input name, through its table entry. A builtin (a constant, a
    parameter, `empty`) has none."""
    nd = NODES.get(op.name)
    return nd.bind(op) if nd is not None else NO_INPUTS


class _Written(dict[str, str]):
    """A template's fields, each written when the template reaches it (writing names variables in
    the order they are met, so the order must be the template's)."""

    def __init__(self, writer: ExpressionWriter, operands: Bound) -> None:
        super().__init__()
        self.writer, self.operands = writer, operands

    def __missing__(self, key: str) -> str:
        if key.startswith("arg_"):
            return self.writer.arg(getattr(self.operands, key.removeprefix("arg_")))
        return self.writer.operand(getattr(self.operands, key))


class ExpressionWriter:
    """The values of one program as OpenSCAD expressions, and the helpers they use."""

    def __init__(self, program: Program) -> None:
        self.program = program
        self.live = program.live()
        self.order = {op: i for i, op in enumerate(self.live)}
        self.uses = Counter(o for op in self.live for o in op.operands)
        self.helpers: set[str] = set()
        self.values = Namer(KEYWORDS | CONSTANTS)
        self.param_names = {p.name: self.values(p.name) for p in program.params}
        self.var_name: dict[Op, str] = {}
        self.var_rhs: dict[Op, str] = {}
        self.cache: dict[Op, Expr] = {}
        self.f32 = self._f32_cone()
        self.scope: Scope | None = None
        self.scoped: dict[Op, Expr] = {}  # the fields written in the current scope
        self.evaluator: Op | None = None  # the node whose scope it is: a refusal inside is its own

    @contextmanager
    def evaluating_in(self, scope: Scope, evaluator: Op) -> Iterator[None]:
        """Write fields as `evaluator` evaluates them in `scope` (a loop over elements) while the
        block runs."""
        outer = self.scope, self.scoped, self.evaluator
        self.scope, self.scoped, self.evaluator = scope, {}, evaluator
        try:
            yield
        finally:
            self.scope, self.scoped, self.evaluator = outer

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

    def ranged(self, op: Op, name: str) -> str:
        """Input `name` of `op`, clamped where Blender clamps a value computed below its minimum
        (a curve circle's resolution, a rectangle's width). Constants were settled at compile time."""
        operand, inp = getattr(inputs(op), name), NODES[op.name].input(name)
        assert inp is not None
        if inp.below != "clamp" or inp.min is None or self.stays_above(operand, inp.min):
            return self.arg(operand)
        return f"max({self.arg(operand)}, {literals.openscad(inp.min)})"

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
        conds, bound = [], nd.bind(op)
        for i in ranges.ranged_inputs(nd, dict(op.attrs)):
            inp = nd.inputs[i]
            operand = getattr(bound, inp.name)
            if inp.below != "empty" or inp.min is None:
                continue
            # One vertex along an axis makes Blender's cube flat: a surface, which no solid shows.
            low = 2 if op.name == "cube" else inp.min
            if not self.stays_above(operand, low):
                conds.append(f"{self.operand(operand)} >= {literals.openscad(low)}")
        return " && ".join(conds)

    def operand(self, op: Op) -> str:
        e = self.expr(op)
        return e.text if e.atomic else f"({e.text})"

    def expr(self, op: Op) -> Expr:
        if is_field(op.type):
            return self._field(op)
        if op in self.cache:
            return self.cache[op]
        e = self._rounded(op, self._expr(op))
        if op.name not in ("const", "param") and (op in self.program.names or self.uses[op] > 1):
            name = self.values(self.program.names.get(op) or f"v{self.order.get(op, len(self.var_name))}")
            self.var_name[op], self.var_rhs[op] = name, e.text
            e = Expr(name, True)
        self.cache[op] = e
        return e

    def _rounded(self, op: Op, e: Expr) -> Expr:
        if op in self.f32 and not op.is_const:
            fn = "pcg_f32v" if single(op.type) == VECTOR else "pcg_f32"
            self.use(fn)
            return Expr(f"{fn}({e.text})", True)
        return e

    def _field(self, op: Op) -> Expr:
        """A field's expression in the current scope: inline, since it changes with the element."""
        if self.scope is None:
            raise UnsupportedError(op, "it is a value per element (a field), which this writer has no form for", FIELD)
        if op not in self.scoped:
            self.scoped[op] = self._rounded(op, self._field_input(op) or self._expr(op))
        return self.scoped[op]

    def _field_input(self, op: Op) -> Expr | None:
        scope, n = self.scope, op.name
        assert scope is not None
        if n == "index":
            return Expr(scope.index, True)
        if n == "position":
            return Expr(scope.position, True)
        if n == "normal":  # one op for every use of `normal`: the refusal is at the node reading it
            why = f"it reads the normal of {scope.elements}, which OpenSCAD's data does not hold"
            raise UnsupportedError(self.evaluator or op, why, NORMAL)
        if n == "rotation.stored":
            why = f"it reads the rotation curve_to_points keeps on {scope.elements}, which OpenSCAD's points lack"
            raise UnsupportedError(self.evaluator or op, why, ROTATION)
        if n in RANDOM:  # the helpers take (…, id, seed), as blender_hash does
            a = inputs(op)
            self.use(RANDOM[n])
            first = (a.probability,) if n == "random_bool" else (a.min, a.max)
            return self.call(RANDOM[n], [*first, a.id, a.seed])
        if n == "rotation.align_euler":
            return Expr(f"{self.align(op)} * PI / 180", False)
        return None

    def align(self, op: Op) -> str:
        """Align Euler to Vector, in degrees (the helper's unit)."""
        a = inputs(op)
        self.use("pcg_align_euler")
        args = (self.degrees(a.rotation), self.arg(a.factor), self.arg(a.vector), str(AXES[str(op.attr("axis"))]))
        return f"pcg_align_euler({', '.join(args)})"

    def _expr(self, op: Op) -> Expr:
        n = op.name
        if op.is_const:
            return Expr(_f32_literal(op.value) if op in self.f32 else literals.openscad(op.value), True)
        if n == "param":
            return Expr(self.param_names[str(op.attr("name"))], True)
        a = inputs(op)
        if n == "math.multiply" and a.b.is_const and a.b.value == -1:  # how `-x` lowers
            return Expr(f"-{self.operand(a.a)}", False)
        if n in TEMPLATES:
            text, atomic = TEMPLATES[n]
            return Expr(text.format_map(_Written(self, a)), atomic)
        if n in INFIX:
            return Expr(f"{self.operand(a.a)} {INFIX[n]} {self.operand(a.b)}", False)
        if n == "math.divide":
            if a.b.is_const and a.b.value != 0:
                return Expr(f"{self.operand(a.a)} / {self.operand(a.b)}", False)
            self.use("pcg_div")
            return self.call("pcg_div", [a.a, a.b])
        if n in CALLS:
            name = CALLS[n]
            if name.startswith("pcg_"):
                self.use(name)
            return self.call(name, [a.a] if NODES[n].input("b") is None else [a.a, a.b])
        family, _, fn = n.partition(".")
        if fn in TRIG and family == "math":
            return Expr(f"{fn}({self.degrees(a.a)})", True)
        if fn in TRIG and family == "vector":
            return Expr(f"[for (pcg_c = {self.arg(a.a)}) {fn}(pcg_c * 180 / PI)]", True)
        if n in COMPONENTWISE:
            if "pcg_fract" in COMPONENTWISE[n]:
                self.use("pcg_fract")
            return Expr(f"[for (pcg_c = {self.arg(a.a)}) {COMPONENTWISE[n].format('pcg_c')}]", True)
        if n in INVERSE_TRIG:
            return Expr(f"{INVERSE_TRIG[n]}(max(-1, min(1, {self.arg(a.a)}))) * PI / 180", False)
        if n == "compare":
            operation = str(op.attr("operation"))
            x, y = self.operand(a.a), self.operand(a.b)
            if operation in ("==", "!="):  # Blender's epsilon of 0.001
                return Expr(f"abs({x} - {y}) {'<=' if operation == '==' else '>'} 0.001", False)
            return Expr(f"{x} {operation} {y}", False)
        if n == "map_range":
            self.use("pcg_map_range")
            operands = (a.value, a.from_min, a.from_max, a.to_min, a.to_max)
            args = ", ".join([*(self.arg(o) for o in operands), "true" if op.attr("clamp") else "false"])
            return Expr(f"pcg_map_range({args})", True)
        if n == "clamp":
            return Expr(f"min(max({self.arg(a.value)}, {self.arg(a.min)}), {self.arg(a.max)})", True)
        if n in ("lerp", "vector.lerp"):
            x, y = self.operand(a.a), self.operand(a.b)
            return Expr(f"{x} + ({y} - {x}) * min(max({self.arg(a.t)}, 0), 1)", False)
        if n == "int":
            mode = INT_MODES[str(op.attr("mode"))]
            if "pcg_trunc" in mode:
                self.use("pcg_trunc")
            return Expr(mode.format(self.arg(a.value)), True)
        if n == "combine_xyz":
            return Expr(f"[{self.arg(a.x)}, {self.arg(a.y)}, {self.arg(a.z)}]", True)
        if n == "separate_xyz":
            return Expr(f"{self.operand(a.vector)}[{'xyz'.index(str(op.attr('axis')))}]", True)
        if n == "switch":
            return Expr(f"{self.operand(a.condition)} ? {self.operand(a.on_true)} : {self.operand(a.on_false)}", False)
        if is_field(op.type):
            raise UnsupportedError(op, "it is a value per element (a field), which this writer has no form for", FIELD)
        raise UnsupportedError(op, "OpenSCAD has no expression for it yet", NO_EXPRESSION)

    def call(self, name: str, operands: Iterable[Op]) -> Expr:
        return Expr(f"{name}({', '.join(self.arg(o) for o in operands)})", True)

    def degrees(self, op: Op) -> str:
        """An angle (or Euler vector) in radians, written in degrees for OpenSCAD."""
        if op.is_const:
            v = op.value
            return (
                degrees_literal(v)
                if isinstance(v, tuple)
                else literals.openscad(float(f"{math.degrees(float(v)):.12g}"))
            )
        if op.name == "math.radians":
            return self.arg(inputs(op).a)
        if op.name == "rotation.align_euler":
            return self.align(op)
        if op.name == "vector.scale":
            scaled = inputs(op)
            if scaled.s.is_const and scaled.s.value == DEG2RAD:
                return self.arg(scaled.a)
        if op.name == "math.multiply":  # a single angle in degrees, as the lowering converts it
            times = inputs(op)
            if times.b.is_const and times.b.value == DEG2RAD:
                return self.arg(times.a)
        return f"{self.operand(op)} * 180 / PI"
