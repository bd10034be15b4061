"""AST → IR. Resolves names, binds arguments, type-checks against the node table, builds ops.

Errors are collected, not raised one at a time: a failed expression lowers to `None`, and anything
built from `None` is skipped silently, so one mistake gives one diagnostic.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypeVar

from proc3d.diagnostics import Diagnostics, NameIndex, Source, Span, did_you_mean, too_deep
from proc3d.ir import mistakes, table
from proc3d.ir import safe_math as sm
from proc3d.ir.build import full_attrs, result_type
from proc3d.ir.core import AttrValue, Op, ParamSpec, Program, Value, const, empty, format_option, param, toposort
from proc3d.ir.schema import In, NodeDef, Opt, Sugar
from proc3d.ir.types import ANY, BOOL, FLOAT, INT, VECTOR, GeometryType, ScalarType, Type, assignable
from proc3d.lang import ast

_ARITH = {"+": "add", "-": "subtract", "*": "multiply", "/": "divide", "%": "mod", "**": "power"}
_DEG = math.pi / 180.0
S = TypeVar("S", bound=ast.Stmt)
_NODE_NAMES = NameIndex([*table.FUNCTIONS, *table.SUGARS])


def program_name(filename: str) -> str:
    if filename.startswith("<"):
        return "program"  # <input>, <stdin>
    stem = re.sub(r"\.pcg$", "", filename.replace("\\", "/").rsplit("/", 1)[-1])
    name = re.sub(r"[^A-Za-z0-9_]", "_", stem) or "program"
    return name if not name[0].isdigit() else "_" + name


@dataclass
class _Arg:
    op: Op | None
    expr: ast.Expr


class Lowerer:
    def __init__(self, module: ast.Module, source: Source) -> None:
        self.module = module
        self.diags = Diagnostics(source)
        self.env: dict[str, Op | None] = {}
        self.names: dict[Op, str] = {}
        self.spans: dict[Op, Span] = {}
        self.body: dict[Op, None] = {}  # insertion-ordered set
        self.params: list[ParamSpec] = []
        self.defined_at: dict[str, Span] = {}
        self.later: dict[str, Span] = {}
        self.referenced: set[str] = set()
        self._name_index: NameIndex | None = None

    # ── bookkeeping ──────────────────────────────────────────────────────────────────────────

    def _emit(self, op: Op, span: Span) -> Op:
        for o in toposort([op], known=self.body):
            self.body[o] = None
            self.spans.setdefault(o, span)
        return op

    def error(self, code: str, message: str, span: Span | None, hint: str | None = None) -> None:
        self.diags.error(code, message, span, hint)

    def _names(self) -> NameIndex:
        # Every name the module defines, indexed once; a lookup keeps those defined so far.
        if self._name_index is None:
            self._name_index = NameIndex(self.later)
        return self._name_index

    # ── statements ───────────────────────────────────────────────────────────────────────────

    def run(self) -> Program:
        if not self.module.statements:
            self.error("PCG007", "the program is empty", Span.point(1, 1), "a program needs at least `out <geometry>`")
            self.diags.raise_if_errors()
        for stmt in self.module.statements:
            if isinstance(stmt, ast.Param | ast.Assign):
                self.later.setdefault(stmt.name, stmt.name_span)
        outputs: list[tuple[Op | None, ast.Output]] = []
        for stmt in self.module.statements:
            if isinstance(stmt, ast.Output):
                outputs.append((self._nested(self.output, stmt), stmt))
            elif self._define(stmt):
                value = self._nested(self._definition, stmt)
                self.env[stmt.name] = value
                if value is not None:
                    self.names.setdefault(value, stmt.name)
        if not outputs:
            lines = self.module_lines()
            end = Span.point(len(lines), len(lines[-1]) + 1)  # where the `out` would go
            self.error("PCG040", "the program has no `out` statement", end, "end it with `out <geometry>`")
        for _, extra in outputs[1:]:
            self.error(
                "PCG041",
                "a program has one `out` statement",
                extra.span,
                "join the parts into one output: out join(a, b)",
            )
        self.diags.raise_if_errors()
        out = outputs[0][0]
        assert out is not None
        self._warn_unused(out)
        self._warn_int_sliders(out)
        return Program(
            name=program_name(self.module.filename),
            params=tuple(self.params),
            body=tuple(self.body),
            output=out,
            names=self.names,
            spans=self.spans,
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

    def _define(self, stmt: ast.Param | ast.Assign) -> bool:
        first = self.defined_at.get(stmt.name)
        if first is not None:
            self.error(
                "PCG014",
                f"'{stmt.name}' is defined twice (first on line {first.line})",
                stmt.name_span,
                "each name is defined once; pick another name for this one",
            )
            return False
        self.defined_at[stmt.name] = stmt.name_span
        return True

    def _warn_unused(self, out: Op) -> None:
        live = set(toposort([out]))
        for stmt in self.module.statements:
            if isinstance(stmt, ast.Param | ast.Assign):
                op = self.env.get(stmt.name)
                # Referenced counts as used even when a conversion made a new op (cylinder(radius=r), r = 2).
                if op is None or op in live or stmt.name in self.referenced:
                    continue
                if isinstance(stmt, ast.Param):
                    self.diags.warning(
                        "PCG100",
                        f"parameter '{stmt.name}' is never used",
                        stmt.name_span,
                        "use it, or remove it so it does not show as a slider that does nothing",
                    )
                else:
                    self.diags.warning(
                        "PCG101",
                        f"'{stmt.name}' is never used",
                        stmt.name_span,
                        "add it to the output (join it in), or remove it",
                    )

    def _warn_int_sliders(self, out: Op) -> None:
        # `in x = 1 [0, 2]` is an int, so its slider moves in steps of 1. That is right for a count,
        # and a surprise when every use takes a float anyway: warn then (PCG105), and only then.
        users: dict[Op, list[tuple[Op, int]]] = {}
        for op in toposort([out]):
            for k, o in enumerate(op.operands):
                users.setdefault(o, []).append((op, k))
        for spec in self.params:
            value = self.env.get(spec.name)
            if spec.type != INT or spec.min is None or value is None or value not in users:
                continue  # a float, a bool, no range, or unused (PCG100 says so)
            if not _needs_int(value, users):
                self.diags.warning(
                    "PCG105",
                    f"int parameter '{spec.name}' only feeds float inputs, so its slider moves in whole steps",
                    self.defined_at[spec.name],
                    f"for a continuous slider write the default with a decimal point: "
                    f"in {spec.name} = {spec.default}.0 [{spec.min}, {spec.max}]",
                )

    def output(self, stmt: ast.Output) -> Op | None:
        op = self.expr(stmt.value)
        if op is None:
            return None
        if not isinstance(op.type, GeometryType):
            self.error(
                "PCG042",
                f"`out` needs geometry, got {op.type}",
                stmt.value.span,
                "output a shape, e.g. out cube(size=value)",
            )
            return None
        if op.type.has("instances"):
            op = self._core("realize", [op], stmt.span)
        return self._emit(op, stmt.span)

    def assign(self, stmt: ast.Assign) -> Op | None:
        op = self.expr(stmt.value)
        return None if op is None else self._emit(op, stmt.span)

    # ── parameters ───────────────────────────────────────────────────────────────────────────

    def literal(self, e: ast.Expr) -> Value | None:
        """The value of a literal (number, bool, vector of numbers, negated number), else None."""
        if isinstance(e, ast.Number):
            return self.number(e)
        if isinstance(e, ast.Bool):
            return e.value
        if isinstance(e, ast.UnaryOp) and e.op == "-" and isinstance(e.operand, ast.Number):
            return self.number(e.operand, negated=True)
        if isinstance(e, ast.Vector):
            parts = [self.literal(c) for c in (e.x, e.y, e.z)]
            if all(isinstance(p, int | float) and not isinstance(p, bool) for p in parts):
                return tuple(float(p) for p in parts)  # type: ignore[arg-type,return-value]
        return None

    def param(self, stmt: ast.Param) -> Op | None:
        reported = len(self.diags.items)
        default = self.literal(stmt.default)
        if default is None and len(self.diags.items) > reported:
            return None  # a number no socket can hold (PCG026), already reported
        if default is None:
            self.error(
                "PCG033",
                f"the default of parameter '{stmt.name}' must be a literal",
                stmt.default.span,
                "write a number, true/false or (x, y, z); compute derived values in a node line",
            )
            return None
        t = const(default).type
        assert isinstance(t, ScalarType)
        lo = hi = None
        if stmt.range is not None:
            lo_e, hi_e = stmt.range
            lo, hi = self.literal(lo_e), self.literal(hi_e)
            span = lo_e.span.merge(hi_e.span)
            if len(self.diags.items) > reported:
                return None
            if t not in (FLOAT, INT):
                self.error(
                    "PCG031",
                    f"a {t} parameter cannot have a range",
                    span,
                    "only int and float parameters take [min, max]",
                )
                return None
            if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in (lo, hi)):
                self.error("PCG031", "range bounds must be number literals", span, "write [min, max]")
                return None
            assert isinstance(lo, int | float) and isinstance(hi, int | float)
            if t == INT and not (isinstance(lo, int) and isinstance(hi, int)):
                self.error(
                    "PCG031",
                    f"the range of int parameter '{stmt.name}' must be whole numbers",
                    span,
                    "write the bounds without a decimal point, or make the default a float",
                )
                return None
            if lo > hi:
                self.error(
                    "PCG031",
                    f"range [{lo}, {hi}] is empty: min is above max",
                    span,
                    f"did you mean [{hi}, {lo}]?",
                )
                return None
            assert isinstance(default, int | float)
            if not lo <= default <= hi:
                self.error(
                    "PCG030",
                    f"default {default} of '{stmt.name}' is outside its range [{lo}, {hi}]",
                    stmt.default.span,
                    "move the default into the range, or widen the range",
                )
                return None
            if t == FLOAT:
                lo, hi = float(lo), float(hi)
        assert lo is None or isinstance(lo, int | float)
        assert hi is None or isinstance(hi, int | float)
        self.params.append(
            ParamSpec(
                stmt.name,
                t,
                const(default).value,
                lo,
                hi,
                stmt.label.value if stmt.label else "",
                stmt.description.value if stmt.description else None,
                stmt.group,
                span=stmt.span,
            )
        )
        return self._emit(param(stmt.name, t), stmt.span)

    # ── expressions ──────────────────────────────────────────────────────────────────────────

    def number(self, e: ast.Number, negated: bool = False) -> int | float | None:
        """A number literal's value, or None (reported: PCG026) when no Blender socket can hold it.

        Ints are 32-bit and floats are 32-bit in Blender: a literal beyond that would be another
        number (or infinity) in every target, and big ints would make folding unbounded."""
        value = -e.value if negated else e.value
        text = ("-" if negated else "") + e.text
        if e.is_int and not (isinstance(value, int) and sm.INT_MIN <= value <= sm.INT_MAX):
            shown = text if len(text) <= 24 else f"{text[:12]}…({len(e.text)} digits)"
            self.error(
                "PCG026",
                f"int {shown} is outside the 32-bit range of Blender's ints",
                e.span,
                f"ints go from {sm.INT_MIN} to {sm.INT_MAX}; write a float (such as 3e9) for a large number",
            )
            return None
        if not sm.representable(float(value), "float"):
            shown = text if len(text) <= 24 else f"{text[:12]}…({len(e.text)} characters)"
            self.error(
                "PCG026",
                f"number {shown} is too large",
                e.span,
                "Blender holds numbers as 32-bit floats: at most about 3.4e38",
            )
            return None
        return value

    def expr(self, e: ast.Expr) -> Op | None:
        if isinstance(e, ast.Number):
            value = self.number(e)
            return None if value is None else const(value)
        if isinstance(e, ast.Bool):
            return const(e.value)
        if isinstance(e, ast.Name):
            return self.name(e)
        if isinstance(e, ast.String):
            self.error(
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
            return self.call(e.target)
        return self.call(e)

    def name(self, e: ast.Name) -> Op | None:
        if e.id in self.env:
            self.referenced.add(e.id)
            return self.env[e.id]
        if e.id in self.later:
            where = self.later[e.id]
            self.error(
                "PCG011",
                f"'{e.id}' is used before its definition on line {where.line}",
                e.span,
                f"move the definition of '{e.id}' above this line",
            )
            return None
        if e.id in table.FUNCTIONS or e.id in table.SUGARS:
            self.error(
                "PCG010",
                f"'{e.id}' is a node, not a value",
                e.span,
                f"call it: {e.id}(…)",
            )
            return None
        hint = self._names().suggest(e.id, self.env) or "define it above with `name = …` or `in name = default`"
        self.error("PCG010", f"unknown name '{e.id}'", e.span, hint)
        return None

    def vector(self, e: ast.Vector) -> Op | None:
        parts = [self.expr(c) for c in (e.x, e.y, e.z)]
        if any(p is None for p in parts):
            return None
        for p, c in zip(parts, (e.x, e.y, e.z), strict=True):
            assert p is not None
            if p.type not in (FLOAT, INT):
                self.error(
                    "PCG020",
                    f"a vector component must be a number, got {p.type}",
                    c.span,
                    "write three numbers (x, y, z); take one from a vector with .x, .y or .z",
                )
                return None
        ops = [self._convert(p, FLOAT) for p in parts if p is not None]
        if all(p.is_const for p in ops):
            return const(tuple(p.value for p in ops))  # type: ignore[arg-type]
        return self._node(table.NODES["combine_xyz"], ops, {}, e.span)

    def attr(self, e: ast.Attr) -> Op | None:
        base = self.expr(e.value)
        if base is None:
            return None
        if base.type != VECTOR:
            self.error(
                "PCG025",
                f"'.{e.name}' needs a vector, got {base.type}",
                e.name_span,
                "only vectors have components .x, .y and .z",
            )
            return None
        if e.name not in ("x", "y", "z"):
            self.error(
                "PCG025",
                f"a vector has no component '{e.name}'",
                e.name_span,
                did_you_mean(e.name, "xyz") or "use .x, .y or .z",
            )
            return None
        return self._node(table.NODES["separate_xyz"], [base], {"axis": e.name}, e.span)

    def unary(self, e: ast.UnaryOp) -> Op | None:
        if e.op == "-" and isinstance(e.operand, ast.Number):
            value = self.number(e.operand, negated=True)  # the literal -2, not an operation
            return None if value is None else const(value)
        x = self.expr(e.operand)
        if x is None:
            return None
        if e.op == "not":
            if not self._need_bool("not", x, e.operand):
                return None
            return self._node(table.NODES["logic.not"], [x], {}, e.span)
        if x.type == VECTOR:
            return self._node(table.NODES["vector.scale"], [x, const(-1.0)], {}, e.span)
        if x.type in (FLOAT, INT):
            return self._node(table.NODES["math.multiply"], [x, const(-1 if x.type == INT else -1.0)], {}, e.span)
        self.error("PCG020", f"cannot negate a {x.type}", e.span, "'-' works on numbers and vectors")
        return None

    def _need_bool(self, word: str, x: Op, sub: ast.Expr) -> bool:
        if x.type == BOOL:
            return True
        hint = (
            "compare first, e.g. n > 0"
            if x.type in (FLOAT, INT)
            else f"'{word}' takes bools: true, false, a comparison"
        )
        self.error("PCG020", f"'{word}' needs a bool, got {x.type}", sub.span, hint)
        return False

    def binop(self, e: ast.BinOp) -> Op | None:
        a, b = self.expr(e.left), self.expr(e.right)
        if a is None or b is None:
            return None
        if e.op in ("and", "or"):
            if not (self._need_bool(e.op, a, e.left) and self._need_bool(e.op, b, e.right)):
                return None
            return self._node(table.NODES[f"logic.{e.op}"], [a, b], {}, e.span)
        if e.op in ("==", "!=", "<", "<=", ">", ">="):
            for x, sub in ((a, e.left), (b, e.right)):
                if x.type not in (FLOAT, INT):
                    self.error(
                        "PCG020",
                        f"'{e.op}' compares numbers, got {x.type}",
                        sub.span,
                        "compare one component at a time, e.g. v.x < 1"
                        if x.type == VECTOR
                        else "comparisons take two numbers; a bool is already true or false",
                    )
                    return None
            return self._node(table.NODES["compare"], [a, b], {"operation": e.op}, e.span)
        fn = _ARITH[e.op]
        for x, sub in ((a, e.left), (b, e.right)):
            if x.type not in (FLOAT, INT, VECTOR):
                self.error(
                    "PCG020",
                    f"'{e.op}' works on numbers and vectors, got {x.type}",
                    sub.span,
                    "combine geometry with join(a, b) or boolean(a, b)"
                    if isinstance(x.type, GeometryType)
                    else "choose between numbers with switch(condition, a, b)",
                )
                return None
        if VECTOR in (a.type, b.type):
            if fn == "multiply" and a.type != b.type:
                v, s = (a, b) if a.type == VECTOR else (b, a)
                return self._node(table.NODES["vector.scale"], [v, self._convert(s, FLOAT)], {}, e.span)
            if f"vector.{fn}" not in table.NODES:
                self.error(
                    "PCG020", f"'{e.op}' is not defined on vectors", e.span, "apply it to each component: v.x, v.y, v.z"
                )
                return None
            ops = [self._convert(x, VECTOR, e.span) for x in (a, b)]
            return self._node(table.NODES[f"vector.{fn}"], ops, {}, e.span)
        if not (a.type == INT and b.type == INT):
            a, b = self._convert(a, FLOAT), self._convert(b, FLOAT)
        return self._node(table.NODES[f"math.{fn}"], [a, b], {}, e.span)

    # ── calls ────────────────────────────────────────────────────────────────────────────────

    def call(self, e: ast.Call) -> Op | None:
        sugar = table.SUGARS.get(e.func)
        candidates = table.FUNCTIONS.get(e.func)
        if sugar is None and candidates is None:
            if e.func in self.env or e.func in self.later:
                self.error("PCG012", f"'{e.func}' is a value, not a node", e.func_span, f"use it by name: {e.func}")
            else:
                hint = (
                    mistakes.node_hint(e.func)
                    or _NODE_NAMES.suggest(e.func)
                    or "see docs/nodes.md for the list of nodes"
                )
                self.error("PCG012", f"unknown node '{e.func}'", e.func_span, hint)
            for a in (*e.args, *(k.value for k in e.kwargs)):
                self.expr(a)  # still report errors inside the arguments
            return None
        if e.kwargs and e.args:
            first_kw = min((k.span.line, k.span.col) for k in e.kwargs)
            late = [a for a in e.args if (a.span.line, a.span.col) > first_kw]
            if late:
                self.error(
                    "PCG018",
                    "a positional argument cannot follow a keyword argument",
                    late[0].span,
                    "give positional arguments first, or name this one too",
                )
                return None
        seen: set[str] = set()
        for k in e.kwargs:
            if k.name in seen:
                self.error("PCG017", f"argument '{k.name}' of {e.func} is given twice", k.span, "give it once")
                return None
            seen.add(k.name)
        args = [_Arg(None if _is_option_literal(a) else self.expr(a), a) for a in e.args]
        kwargs = {
            k.name: (k, _Arg(None if _is_option_literal(k.value) else self.expr(k.value), k.value)) for k in e.kwargs
        }
        if any(a.op is None and not _is_option_literal(a.expr) for a in args) or any(
            v.op is None and not _is_option_literal(v.expr) for _, v in kwargs.values()
        ):
            self._check_keyword_names(e, sugar, candidates)  # still worth saying, argument values aside
            return None
        if sugar is not None:
            return self._sugar(sugar, e, args, kwargs)
        assert candidates is not None
        node = self._pick(candidates, args, kwargs)
        preset = table.resolve_alias(e.func, node)
        bound = self._bind(e.func, node.inputs, node.options, e, args, kwargs, node.variadic, preset)
        if bound is None:
            return None
        ops, attrs, exprs = bound
        return self._typed_node(node, ops, attrs, e, exprs)

    def _check_keyword_names(self, e: ast.Call, sugar: Sugar | None, candidates: Sequence[NodeDef] | None) -> None:
        sig = sugar if sugar is not None else (candidates[0] if candidates else None)
        if sig is None:
            return
        names = [i.name for i in sig.inputs] + [o.name for o in sig.options]
        for kw in e.kwargs:
            if kw.name not in names:
                hint = _argument_hint(e.func, kw.name, sig.inputs, sig.options)
                self.error("PCG013", f"{e.func} has no argument '{kw.name}'", kw.span, hint)

    def _pick(
        self, candidates: Sequence[NodeDef], args: list[_Arg], kwargs: dict[str, tuple[ast.Keyword, _Arg]]
    ) -> NodeDef:
        # Overloads (abs, min, lerp…) come float-first; a vector operand selects the vector form.
        if len(candidates) == 1:
            return candidates[0]
        types = [a.op.type for a in args if a.op is not None] + [
            v.op.type for _, v in kwargs.values() if v.op is not None
        ]
        if VECTOR in types:
            for c in candidates:
                if any(i.type == VECTOR for i in c.inputs):
                    return c
        return candidates[0]

    def _bind(
        self,
        fname: str,
        inputs: tuple[In, ...],
        options: tuple[Opt, ...],
        e: ast.Call,
        args: list[_Arg],
        kwargs: dict[str, tuple[ast.Keyword, _Arg]],
        variadic: bool,
        preset: dict[str, str | bool],
    ) -> tuple[list[Op], dict[str, AttrValue], list[ast.Expr | None]] | None:
        ok = True
        if variadic:
            for name, (kw, _) in kwargs.items():
                self.error(
                    "PCG013",
                    f"{fname} takes no keyword arguments, got '{name}'",
                    kw.span,
                    f"write {fname}(a, b, …)",
                )
                ok = False
            return ([a.op for a in args if a.op is not None], {}, [a.expr for a in args]) if ok else None
        slots: dict[str, _Arg] = {}
        for i, a in enumerate(args):
            if i >= len(inputs):
                n = len(inputs)
                self.error(
                    "PCG016",
                    f"{fname} takes at most {n} positional argument{'s' if n != 1 else ''}, got {len(args)}",
                    a.expr.span,
                    _signature_hint(fname, inputs, options),
                )
                return None
            if _is_option_literal(a.expr) and a.op is None:
                named = ", ".join(f'{o.name}="…"' for o in options if isinstance(o.default, str))
                self.error(
                    "PCG023",
                    f"a string argument must be given by name; {fname} takes {inputs[i].name} here",
                    a.expr.span,
                    f"options are keyword arguments: {named}" if named else f"{fname} has no string options",
                )
                return None
            slots[inputs[i].name] = a
        attrs: dict[str, AttrValue] = dict(preset)
        for name, (kw, a) in kwargs.items():
            opt = next((o for o in options if o.name == name), None)
            inp = next((i for i in inputs if i.name == name), None)
            if opt is not None:
                if name in preset:
                    self.error(
                        "PCG017",
                        f"'{fname}' already sets {name}={format_option(preset[name])}",
                        kw.span,
                        f"use boolean(…, {name}=…) instead",
                    )
                    ok = False
                    continue
                value = self._option(fname, opt, a.expr)
                if value is None:
                    ok = False
                else:
                    attrs[name] = value
            elif inp is not None:
                if name in slots:
                    self.error(
                        "PCG017",
                        f"argument '{name}' of {fname} is given twice",
                        kw.span,
                        "give it once, by position or by name",
                    )
                    ok = False
                    continue
                if a.op is None:
                    self.expr(a.expr)
                    ok = False
                    continue
                slots[name] = a
            else:
                hint = _argument_hint(fname, name, inputs, options)
                self.error("PCG013", f"{fname} has no argument '{name}'", kw.span, hint)
                ok = False
        ops: list[Op] = []
        exprs: list[ast.Expr | None] = []
        for inp in inputs:
            if inp.name in slots:
                got = slots[inp.name]
                assert got.op is not None
                ops.append(got.op)
                exprs.append(got.expr)
            elif (default := _left_out(inp)) is not None:
                ops.append(default)
                exprs.append(None)
            else:
                self.error(
                    "PCG015",
                    f"{fname} needs argument '{inp.name}'",
                    e.span,
                    _signature_hint(fname, inputs, options),
                )
                ok = False
        return (ops, attrs, exprs) if ok else None

    def _option(self, fname: str, opt: Opt, e: ast.Expr) -> AttrValue | None:
        value: str | bool | None = None
        if isinstance(e, ast.String | ast.Bool):
            value = e.value
        choices = ", ".join(format_option(c) for c in opt.choices)
        if value is None or isinstance(value, bool) != isinstance(opt.default, bool):
            self.error(
                "PCG023",
                f"option '{opt.name}' of {fname} must be a literal "
                + ("true or false" if isinstance(opt.default, bool) else "string"),
                e.span,
                f"one of {choices}",
            )
            return None
        if value not in opt.choices:
            hint = did_you_mean(str(value), [str(c) for c in opt.choices]) if isinstance(value, str) else None
            self.error(
                "PCG022",
                f"{format_option(value)} is not a choice for option '{opt.name}' of {fname}",
                e.span,
                (hint + f" (choices: {choices})") if hint else f"choices: {choices}",
            )
            return None
        return value

    def _sugar(
        self, sugar: Sugar, e: ast.Call, args: list[_Arg], kwargs: dict[str, tuple[ast.Keyword, _Arg]]
    ) -> Op | None:
        if sugar.uniform and len(args) == 3 and not kwargs:
            self.error(
                "PCG016",
                f"{sugar.name} takes one uniform factor or three factors",
                e.span,
                f"write {sugar.name}(g, s) or {sugar.name}(g, x, y, z)",
            )
            return None
        bound = self._bind(sugar.name, sugar.inputs, sugar.options, e, args, kwargs, False, {})
        if bound is None:
            return None
        ops, _, exprs = bound
        checked = self._check_inputs(sugar.name, sugar.inputs, ops, exprs, e)
        if checked is None:
            return None
        geometry, x, y, z = checked
        if sugar.uniform and len(args) == 2 and not kwargs:
            y = z = x  # S(g, s): one factor for every axis
        # The node it expands to, called with the vector by name: fitting it to `into` turns
        # degrees into radians when that input is an angle; the other inputs take their defaults.
        node = table.NODES[sugar.expands_to]
        given = {sugar.inputs[0].name: geometry, sugar.into: self.vector_of(x, y, z, e.span)}
        operands: list[Op] = []
        for inp in node.inputs:
            op = given[inp.name] if inp.name in given else _left_out(inp)
            assert op is not None, (sugar.name, inp.name)  # tests/test_lower.py holds the entries to this
            operands.append(op)
        return self._typed_node(node, operands, {}, e, [None] * len(operands))

    def vector_of(self, x: Op, y: Op, z: Op, span: Span) -> Op:
        if x.is_const and y.is_const and z.is_const:
            return const((float(x.value), float(y.value), float(z.value)))  # type: ignore[arg-type]
        return self._core("combine_xyz", [x, y, z], span)

    def _radians(self, v: Op, span: Span) -> Op:
        if v.is_const:
            return const(tuple(c * _DEG for c in v.value))  # type: ignore[union-attr,arg-type]
        return self._core("vector.scale", [v, const(_DEG)], span)

    def _check_inputs(
        self,
        fname: str,
        inputs: tuple[In, ...],
        ops: list[Op],
        exprs: list[ast.Expr | None],
        e: ast.Call,
        keep_int: bool = False,
    ) -> list[Op] | None:
        out: list[Op] = []
        ok = True
        for inp, op, sub in zip(inputs, ops, exprs, strict=True):
            span = sub.span if sub is not None else e.span
            conv = self._fit(fname, inp, op, span, keep_int)
            if conv is None:
                ok = False
            else:
                out.append(conv)
        return out if ok else None

    def _fit(self, fname: str, inp: In, op: Op, span: Span, keep_int: bool = False) -> Op | None:
        """Check one operand against its input, converting where PCG converts implicitly."""
        want = inp.type
        if isinstance(want, GeometryType):
            if not isinstance(op.type, GeometryType):
                self.error(
                    "PCG020",
                    f"argument '{inp.name}' of {fname} expects geometry, got {op.type}",
                    span,
                    "pass a shape here, e.g. cube() or a named part",
                )
                return None
            if not assignable(op.type, want):
                need = str(want)
                self.error(
                    "PCG021",
                    f"argument '{inp.name}' of {fname} expects a {need}, got {op.type}",
                    span,
                    _kind_hint(need, str(op.type)),
                )
                return None
        elif want == VECTOR and op.type in (FLOAT, INT):
            op = self._convert(op, VECTOR, span)
        elif want == INT and op.type == FLOAT:
            self.error(
                "PCG024",
                f"argument '{inp.name}' of {fname} expects an int, got a float",
                span,
                'convert explicitly: int(x) truncates, int(x, mode="round") rounds',
            )
            return None
        elif not assignable(op.type, want):
            hint = mistakes.node_hint(_pcg_name(fname)) if isinstance(op.type, GeometryType) else None
            if want == FLOAT and op.type == VECTOR:
                hint = "pick a component with .x, .y or .z"
                sugar = table.SUGARS.get(fname)
                if sugar is not None:
                    hint += f"; to {sugar.verb} by a vector use {sugar.expands_to}(g, {sugar.into}=v)"
            elif op.type == BOOL and want in (FLOAT, INT, VECTOR):
                hint = f"a bool is not a number: for '{inp.name}' choose a value with switch(condition, a, b)"
            elif want == BOOL and op.type in (FLOAT, INT):
                hint = "compare to get a bool, e.g. n > 0"
            elif hint is None:
                hint = f"'{inp.name}' takes {'a ' if not isinstance(want, GeometryType) else ''}{want}"
            self.error("PCG020", f"argument '{inp.name}' of {fname} expects {want}, got {op.type}", span, hint)
            return None
        if inp.angle:
            op = self._radians(op, span)
        if want == FLOAT and op.is_const and op.type == INT and not keep_int:
            op = const(float(op.value))  # type: ignore[arg-type]
        return op

    def _convert(self, op: Op, want: ScalarType, span: Span | None = None) -> Op:
        if op.type == want or want != VECTOR:
            return const(float(op.value)) if op.is_const and want == FLOAT and op.type == INT else op  # type: ignore[arg-type]
        if op.is_const:
            return const(op.value, VECTOR)
        return self._core("combine_xyz", [op, op, op], span or Span.point(1, 1))

    def _typed_node(
        self,
        node: NodeDef,
        ops: list[Op],
        attrs: dict[str, AttrValue],
        e: ast.Node,
        exprs: Sequence[ast.Expr | None],
    ) -> Op | None:
        fname = node.overload or node.name
        if node.variadic:
            fitted: list[Op] = []
            for op, sub in zip(ops, exprs, strict=True):
                f = self._fit(fname, node.inputs[0], op, sub.span if sub else e.span)
                if f is None:
                    return None
                fitted.append(f)
            return self._node(node, fitted, attrs, e.span)
        if not isinstance(e, ast.Call):
            e = ast.Call(fname, (), (), span=e.span, func_span=e.span)
        keep_int = node.int_closed and all(o.type == INT for o in ops)  # abs(-3) stays an int
        checked = self._check_inputs(fname, node.inputs, ops, list(exprs), e, keep_int)
        if checked is None:
            return None
        return self._node(node, checked, attrs, e.span)

    def _core(self, name: str, ops: Sequence[Op], span: Span) -> Op:
        """A node the lowering itself inserts (conversions, realize): well-typed by construction."""
        op = self._node(table.NODES[name], ops, {}, span)
        assert op is not None, name
        return op

    def _node(self, node: NodeDef, ops: Sequence[Op], attrs: dict[str, AttrValue], span: Span) -> Op | None:
        all_attrs = full_attrs(node, attrs)
        t = result_type(node, [o.type for o in ops], all_attrs)
        if isinstance(t, str):
            self.error("PCG020", t, span, _type_hint(node))
            return None
        if t == FLOAT and any(i.type == ANY for i in node.inputs):
            # An input of any type takes the result's: switch(c, 1, 2.5) is a float switch of 1.0 and 2.5.
            ops = [self._convert(o, FLOAT) if i.type == ANY else o for i, o in zip(node.inputs, ops, strict=True)]
        op = Op.make(node.name, ops, all_attrs, t)
        self.spans.setdefault(op, span)
        return op


def _left_out(inp: In) -> Op | None:
    """The operand of an input the call leaves out: its default, nothing for an optional geometry,
    or None when it is required."""
    if inp.default is not None:
        return const(inp.default, inp.type if isinstance(inp.type, ScalarType) and inp.type != ANY else None)
    return empty() if inp.optional_geometry else None


def _needs_int(value: Op, users: dict[Op, list[tuple[Op, int]]]) -> bool:
    """Whether an int value reaches an input declared int (a count), directly or through int
    results (n + 1, switch(c, n, 2)); a float input or a comparison takes any number."""
    stack, seen = [value], {value}
    while stack:
        v = stack.pop()
        for user, k in users.get(v, ()):
            nd = table.NODES[user.name]
            declared = nd.inputs[0] if nd.variadic else nd.inputs[k]
            if declared.type == INT:
                return True
            if user.type == INT and user not in seen:
                seen.add(user)
                stack.append(user)
    return False


def _type_hint(node: NodeDef) -> str:
    if node.name == "switch":
        return "give both branches the same type: two shapes, or two numbers"
    if node.name == "join":
        return "join takes shapes only"
    return f"docs/nodes.md lists what {node.overload or node.name} takes"


def _is_option_literal(e: ast.Expr) -> bool:
    return isinstance(e, ast.String)


def _kind_hint(need: str, got: str) -> str:
    if need == "curve" and "mesh" in got:
        return "start from a curve: rectangle, curve_circle or curve_line"
    if need == "mesh" and "curve" in got:
        return "make a mesh first: fill(curve) or curve_to_mesh(curve, profile)"
    if need == "mesh" and "instances" in got:
        return "realize the instances first: realize(…)"
    return f"pass a {need}"


def _pcg_name(fname: str) -> str:
    """The PCG name of a called function: an alias (box, sphere) gives its node's name."""
    nodes = table.FUNCTIONS.get(fname)
    return (nodes[0].overload or nodes[0].name) if nodes else fname


def _argument_hint(fname: str, name: str, inputs: tuple[In, ...], options: tuple[Opt, ...]) -> str:
    """For an unknown keyword: a known mistake's fix, else the closest real name, else the signature."""
    names = [i.name for i in inputs] + [o.name for o in options]
    return (
        mistakes.argument_hint(_pcg_name(fname), name, fname)
        or did_you_mean(name, names)
        or _signature_hint(fname, inputs, options)
    )


def _signature_hint(fname: str, inputs: tuple[In, ...], options: tuple[Opt, ...]) -> str:
    parts = [i.name if i.required else f"{i.name}={_show_default(i)}" for i in inputs]
    parts += [f"{o.name}={format_option(o.default)}" for o in options]
    return f"{fname}({', '.join(parts)})"


def _show_default(i: In) -> str:
    if i.optional_geometry and i.default is None:
        return "nothing"
    from proc3d.ir.core import format_value

    assert i.default is not None
    return format_value(i.default)


def lower(module: ast.Module, source: Source) -> tuple[Program, Diagnostics]:
    """Lower a parsed module. Raises PCGError on errors; returns warnings with the program."""
    lw = Lowerer(module, source)
    return lw.run(), lw.diags


__all__ = ["BOOL", "Lowerer", "Type", "lower", "program_name"]
