"""The lowering driver: walks the module's statements and expressions and builds the program,
handing names to the scope, calls to the call binder and `in` statements to the parameters.

Errors are collected, not raised one at a time: a failed expression lowers to `None`, and anything
built from `None` is skipped silently, so one mistake gives one diagnostic.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import TypeVar

from proc3d.diagnostics import Diagnostics, Source, Span, did_you_mean, too_deep
from proc3d.ir import table
from proc3d.ir.core import Op, ParamSpec, Program, const, param, toposort
from proc3d.ir.lower.calls import CallBinder
from proc3d.ir.lower.literals import number
from proc3d.ir.lower.names import Scope
from proc3d.ir.lower.ops import OpBuilder
from proc3d.ir.lower.params import param_spec, warn_int_sliders
from proc3d.ir.types import BOOL, FLOAT, INT, VECTOR, GeometryType, single
from proc3d.lang import ast

_ARITH = {"+": "add", "-": "subtract", "*": "multiply", "/": "divide", "%": "mod", "**": "power"}
S = TypeVar("S", bound=ast.Stmt)


def program_name(filename: str) -> str:
    if filename.startswith("<"):
        return "program"  # <input>, <stdin>
    stem = re.sub(r"\.pcg$", "", filename.replace("\\", "/").rsplit("/", 1)[-1])
    name = re.sub(r"[^A-Za-z0-9_]", "_", stem) or "program"
    return name if not name[0].isdigit() else "_" + name


class Lowerer:
    def __init__(self, module: ast.Module, source: Source) -> None:
        self.module = module
        self.diags = Diagnostics(source)
        self.scope = Scope(self.diags, module.statements)
        self.builder = OpBuilder(self.diags)
        self.calls = CallBinder(self.diags, self.builder, self.scope, self.expr)
        self.names: dict[Op, str] = {}
        self.body: dict[Op, None] = {}  # insertion-ordered set
        self.params: list[ParamSpec] = []

    # ── bookkeeping ──────────────────────────────────────────────────────────────────────────

    def _emit(self, op: Op, span: Span) -> Op:
        for o in toposort([op], known=self.body):
            self.body[o] = None
            self.builder.spans.setdefault(o, span)
        return op

    # ── statements ───────────────────────────────────────────────────────────────────────────

    def run(self) -> Program:
        if not self.module.statements:
            self.diags.error(
                "PCG007", "the program is empty", Span.point(1, 1), "a program needs at least `out <geometry>`"
            )
            self.diags.raise_if_errors()
        outputs: list[tuple[Op | None, ast.Output]] = []
        for stmt in self.module.statements:
            if isinstance(stmt, ast.Output):
                outputs.append((self._nested(self.output, stmt), stmt))
            elif self.scope.define(stmt):
                value = self._nested(self._definition, stmt)
                self.scope.env[stmt.name] = value
                if value is not None:
                    self.names.setdefault(value, stmt.name)
        if not outputs:
            lines = self.module_lines()
            end = Span.point(len(lines), len(lines[-1]) + 1)  # where the `out` would go
            self.diags.error("PCG040", "the program has no `out` statement", end, "end it with `out <geometry>`")
        for _, extra in outputs[1:]:
            self.diags.error(
                "PCG041",
                "a program has one `out` statement",
                extra.span,
                "join the parts into one output: out join(a, b)",
            )
        self.diags.raise_if_errors()
        out = outputs[0][0]
        assert out is not None
        self.scope.warn_unused(self.module.statements, out)
        warn_int_sliders(self.diags, self.params, self.scope, out)
        return Program(
            name=program_name(self.module.filename),
            params=tuple(self.params),
            body=tuple(self.body),
            output=out,
            names=self.names,
            spans=self.builder.spans,
            source=self.diags.source,
        )

    def module_lines(self) -> list[str]:
        source = self.diags.source
        return (source.lines if source is not None else []) or [""]

    def _nested(self, lower_stmt: Callable[[S], Op | None], stmt: S) -> Op | None:
        """Lower one statement; one nested deeper than Python's recursion is PCG008 at its span."""
        try:
            return lower_stmt(stmt)
        except RecursionError:
            self.diags.add(too_deep(stmt.span))
            return None

    def _definition(self, stmt: ast.Param | ast.Assign) -> Op | None:
        return self.param(stmt) if isinstance(stmt, ast.Param) else self.assign(stmt)

    def output(self, stmt: ast.Output) -> Op | None:
        op = self.expr(stmt.value)
        if op is None:
            return None
        if not isinstance(op.type, GeometryType):
            self.diags.error(
                "PCG042",
                f"`out` needs geometry, got {op.type}",
                stmt.value.span,
                "output a shape, e.g. out cube(size=value)",
            )
            return None
        if op.type.has("instances"):
            op = self.builder.core("realize", [op], stmt.span)
        return self._emit(op, stmt.span)

    def assign(self, stmt: ast.Assign) -> Op | None:
        op = self.expr(stmt.value)
        return None if op is None else self._emit(op, stmt.span)

    # ── parameters ───────────────────────────────────────────────────────────────────────────

    def param(self, stmt: ast.Param) -> Op | None:
        spec = param_spec(self.diags, stmt)
        if spec is None:
            return None
        self.params.append(spec)
        return self._emit(param(stmt.name, spec.type), stmt.span)

    # ── expressions ──────────────────────────────────────────────────────────────────────────

    def expr(self, e: ast.Expr) -> Op | None:
        if isinstance(e, ast.Number):
            value = number(self.diags, e)
            return None if value is None else const(value)
        if isinstance(e, ast.Bool):
            return const(e.value)
        if isinstance(e, ast.Name):
            return self.scope.lookup(e)
        if isinstance(e, ast.String):
            self.diags.error(
                "PCG023",
                "a string is only allowed as the value of an option",
                e.span,
                'options are given by name, e.g. boolean(a, b, operation="union")',
            )
            return None
        if isinstance(e, ast.Vector):
            return self.vector(e)
        if isinstance(e, ast.Attr):
            return self.attr(e)
        if isinstance(e, ast.UnaryOp):
            return self.unary(e)
        if isinstance(e, ast.BinOp):
            return self.binop(e)
        if isinstance(e, ast.Pipe):
            return self.calls.call(e.target)
        return self.calls.call(e)

    def vector(self, e: ast.Vector) -> Op | None:
        parts = [self.expr(c) for c in (e.x, e.y, e.z)]
        if any(p is None for p in parts):
            return None
        for p, c in zip(parts, (e.x, e.y, e.z), strict=True):
            assert p is not None
            if single(p.type) not in (FLOAT, INT):
                self.diags.error(
                    "PCG020",
                    f"a vector component must be a number, got {p.type}",
                    c.span,
                    "write three numbers (x, y, z); take one from a vector with .x, .y or .z",
                )
                return None
        ops = [self.builder.convert(p, FLOAT) for p in parts if p is not None]
        if all(p.is_const for p in ops):
            return const(tuple(p.value for p in ops))  # type: ignore[arg-type]
        return self.builder.node(table.NODES["combine_xyz"], ops, {}, e.span)

    def attr(self, e: ast.Attr) -> Op | None:
        base = self.expr(e.value)
        if base is None:
            return None
        if single(base.type) != VECTOR:
            self.diags.error(
                "PCG025",
                f"'.{e.name}' needs a vector, got {base.type}",
                e.name_span,
                "only vectors have components .x, .y and .z",
            )
            return None
        if e.name not in ("x", "y", "z"):
            self.diags.error(
                "PCG025",
                f"a vector has no component '{e.name}'",
                e.name_span,
                did_you_mean(e.name, "xyz") or "use .x, .y or .z",
            )
            return None
        return self.builder.node(table.NODES["separate_xyz"], [base], {"axis": e.name}, e.span)

    def unary(self, e: ast.UnaryOp) -> Op | None:
        if e.op == "-" and isinstance(e.operand, ast.Number):
            value = number(self.diags, e.operand, negated=True)  # the literal -2, not an operation
            return None if value is None else const(value)
        x = self.expr(e.operand)
        if x is None:
            return None
        if e.op == "not":
            if not self._need_bool("not", x, e.operand):
                return None
            return self.builder.node(table.NODES["logic.not"], [x], {}, e.span)
        if single(x.type) == VECTOR:
            return self.builder.node(table.NODES["vector.scale"], [x, const(-1.0)], {}, e.span)
        if single(x.type) in (FLOAT, INT):
            return self.builder.node(
                table.NODES["math.multiply"], [x, const(-1 if single(x.type) == INT else -1.0)], {}, e.span
            )
        self.diags.error("PCG020", f"cannot negate a {x.type}", e.span, "'-' works on numbers and vectors")
        return None

    def _need_bool(self, word: str, x: Op, sub: ast.Expr) -> bool:
        if single(x.type) == BOOL:
            return True
        hint = (
            "compare first, e.g. n > 0"
            if single(x.type) in (FLOAT, INT)
            else f"'{word}' takes bools: true, false, a comparison"
        )
        self.diags.error("PCG020", f"'{word}' needs a bool, got {x.type}", sub.span, hint)
        return False

    def binop(self, e: ast.BinOp) -> Op | None:
        a, b = self.expr(e.left), self.expr(e.right)
        if a is None or b is None:
            return None
        if e.op in ("and", "or"):
            if not (self._need_bool(e.op, a, e.left) and self._need_bool(e.op, b, e.right)):
                return None
            return self.builder.node(table.NODES[f"logic.{e.op}"], [a, b], {}, e.span)
        if e.op in ("==", "!=", "<", "<=", ">", ">="):
            for x, sub in ((a, e.left), (b, e.right)):
                if single(x.type) not in (FLOAT, INT):
                    self.diags.error(
                        "PCG020",
                        f"'{e.op}' compares numbers, got {x.type}",
                        sub.span,
                        "compare one component at a time, e.g. v.x < 1"
                        if single(x.type) == VECTOR
                        else "comparisons take two numbers; a bool is already true or false",
                    )
                    return None
            return self.builder.node(table.NODES["compare"], [a, b], {"operation": e.op}, e.span)
        fn = _ARITH[e.op]
        for x, sub in ((a, e.left), (b, e.right)):
            if single(x.type) not in (FLOAT, INT, VECTOR):
                self.diags.error(
                    "PCG020",
                    f"'{e.op}' works on numbers and vectors, got {x.type}",
                    sub.span,
                    "combine geometry with join(a, b) or boolean(a, b)"
                    if isinstance(x.type, GeometryType)
                    else "choose between numbers with switch(condition, a, b)",
                )
                return None
        if VECTOR in (single(a.type), single(b.type)):
            if fn == "multiply" and single(a.type) != single(b.type):
                v, s = (a, b) if single(a.type) == VECTOR else (b, a)
                return self.builder.node(table.NODES["vector.scale"], [v, self.builder.convert(s, FLOAT)], {}, e.span)
            if f"vector.{fn}" not in table.NODES:
                self.diags.error(
                    "PCG020", f"'{e.op}' is not defined on vectors", e.span, "apply it to each component: v.x, v.y, v.z"
                )
                return None
            ops = [self.builder.convert(x, VECTOR, e.span) for x in (a, b)]
            return self.builder.node(table.NODES[f"vector.{fn}"], ops, {}, e.span)
        if not (single(a.type) == INT and single(b.type) == INT):
            a, b = self.builder.convert(a, FLOAT), self.builder.convert(b, FLOAT)
        return self.builder.node(table.NODES[f"math.{fn}"], [a, b], {}, e.span)


def lower(module: ast.Module, source: Source) -> tuple[Program, Diagnostics]:
    """Lower a parsed module. Raises PCGError on errors; returns warnings with the program."""
    lw = Lowerer(module, source)
    return lw.run(), lw.diags
