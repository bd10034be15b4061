"""Call binding: a call's arguments bound to its node's inputs and options, each operand checked
against its input's type and converted where PCG converts implicitly; a shorthand (T, R, S)
expanded into the node its entry names."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from proc3d.diagnostics import Diagnostics, Span, did_you_mean
from proc3d.ir import mistakes, table
from proc3d.ir.build import full_attrs, misplaced_fields
from proc3d.ir.build import node as build_node
from proc3d.ir.core import AttrValue, Op, const, empty, format_option, toposort
from proc3d.ir.lower.hints import argument_hint, kind_hint, pcg_name, signature_hint
from proc3d.ir.lower.names import Scope
from proc3d.ir.lower.ops import OpBuilder
from proc3d.ir.schema import In, NodeDef, Opt, Sugar
from proc3d.ir.types import ANY, BOOL, FLOAT, INT, VECTOR, GeometryType, ScalarType, assignable, single
from proc3d.lang import ast


@dataclass
class _Arg:
    op: Op | None
    expr: ast.Expr


class CallBinder:
    def __init__(
        self, diags: Diagnostics, builder: OpBuilder, scope: Scope, lower_expr: Callable[[ast.Expr], Op | None]
    ) -> None:
        self.diags = diags
        self.builder = builder
        self.scope = scope
        self.lower_expr = lower_expr  # the lowering of an argument (calls nest)

    def call(self, e: ast.Call) -> Op | None:
        sugar = table.SUGARS.get(e.func)
        candidates = table.FUNCTIONS.get(e.func)
        if sugar is None and candidates is None:
            self.scope.unknown_node(e)
            for a in (*e.args, *(k.value for k in e.kwargs)):
                self.lower_expr(a)  # still report errors inside the arguments
            return None
        if e.kwargs and e.args:
            first_kw = min((k.span.line, k.span.col) for k in e.kwargs)
            late = [a for a in e.args if (a.span.line, a.span.col) > first_kw]
            if late:
                self.diags.error(
                    "PCG018",
                    "a positional argument cannot follow a keyword argument",
                    late[0].span,
                    "give positional arguments first, or name this one too",
                )
                return None
        seen: set[str] = set()
        for k in e.kwargs:
            if k.name in seen:
                self.diags.error("PCG017", f"argument '{k.name}' of {e.func} is given twice", k.span, "give it once")
                return None
            seen.add(k.name)
        args = [_Arg(None if _is_option_literal(a) else self.lower_expr(a), a) for a in e.args]
        kwargs = {
            k.name: (k, _Arg(None if _is_option_literal(k.value) else self.lower_expr(k.value), k.value))
            for k in e.kwargs
        }
        if any(a.op is None and not _is_option_literal(a.expr) for a in args) or any(
            v.op is None and not _is_option_literal(v.expr) for _, v in kwargs.values()
        ):
            self._check_keyword_names(e, sugar, candidates)  # still worth saying, argument values aside
            return None
        if sugar is not None:
            return self._sugar(sugar, e, args, kwargs)
        assert candidates is not None
        node = _pick(candidates, args, kwargs)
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
                hint = argument_hint(e.func, kw.name, sig.inputs, sig.options)
                self.diags.error("PCG013", f"{e.func} has no argument '{kw.name}'", kw.span, hint)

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
                self.diags.error(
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
                self.diags.error(
                    "PCG016",
                    f"{fname} takes at most {n} positional argument{'s' if n != 1 else ''}, got {len(args)}",
                    a.expr.span,
                    signature_hint(fname, inputs, options),
                )
                return None
            if _is_option_literal(a.expr) and a.op is None:
                named = ", ".join(f'{o.name}="…"' for o in options if isinstance(o.default, str))
                self.diags.error(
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
                    self.diags.error(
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
                    self.diags.error(
                        "PCG017",
                        f"argument '{name}' of {fname} is given twice",
                        kw.span,
                        "give it once, by position or by name",
                    )
                    ok = False
                    continue
                if a.op is None:
                    self.lower_expr(a.expr)
                    ok = False
                    continue
                slots[name] = a
            else:
                hint = argument_hint(fname, name, inputs, options)
                self.diags.error("PCG013", f"{fname} has no argument '{name}'", kw.span, hint)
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
                self.diags.error(
                    "PCG015",
                    f"{fname} needs argument '{inp.name}'",
                    e.span,
                    signature_hint(fname, inputs, options),
                )
                ok = False
        return (ops, attrs, exprs) if ok else None

    def _option(self, fname: str, opt: Opt, e: ast.Expr) -> AttrValue | None:
        value: str | bool | None = None
        if isinstance(e, ast.String | ast.Bool):
            value = e.value
        choices = ", ".join(format_option(c) for c in opt.choices)
        if value is None or isinstance(value, bool) != isinstance(opt.default, bool):
            self.diags.error(
                "PCG023",
                f"option '{opt.name}' of {fname} must be a literal "
                + ("true or false" if isinstance(opt.default, bool) else "string"),
                e.span,
                f"one of {choices}",
            )
            return None
        if value not in opt.choices:
            hint = did_you_mean(str(value), [str(c) for c in opt.choices]) if isinstance(value, str) else None
            self.diags.error(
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
            self.diags.error(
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
        given = {sugar.inputs[0].name: geometry, sugar.into: self.builder.vector_of(x, y, z, e.span)}
        operands: list[Op] = []
        for inp in node.inputs:
            op = given[inp.name] if inp.name in given else _left_out(inp)
            assert op is not None, (sugar.name, inp.name)  # tests/test_lower.py holds the entries to this
            operands.append(op)
        return self._typed_node(node, operands, {}, e, [None] * len(operands))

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
        got = single(op.type)  # whether a field may go here is the node's question (_misplaced_field)
        if isinstance(want, GeometryType):
            if not isinstance(op.type, GeometryType):
                self.diags.error(
                    "PCG020",
                    f"argument '{inp.name}' of {fname} expects geometry, got {op.type}",
                    span,
                    "pass a shape here, e.g. cube() or a named part",
                )
                return None
            if not assignable(op.type, want):
                need = str(want)
                self.diags.error(
                    "PCG021",
                    f"argument '{inp.name}' of {fname} expects a {need}, got {op.type}",
                    span,
                    kind_hint(need, str(op.type)),
                )
                return None
        elif want == VECTOR and got in (FLOAT, INT):
            op = self.builder.convert(op, VECTOR, span)
        elif want == INT and got == FLOAT:
            self.diags.error(
                "PCG024",
                f"argument '{inp.name}' of {fname} expects an int, got a float",
                span,
                'convert explicitly: int(x) truncates, int(x, mode="round") rounds',
            )
            return None
        elif not assignable(got, want):
            hint = mistakes.node_hint(pcg_name(fname)) if isinstance(op.type, GeometryType) else None
            if inp.name == "selection" and want == BOOL:
                hint = "a selection is a bool per element: compare, e.g. index % 2 == 0 or position.z > 0"
            elif want == FLOAT and got == VECTOR:
                hint = "pick a component with .x, .y or .z"
                sugar = table.SUGARS.get(fname)
                if sugar is not None:
                    hint += f"; to {sugar.verb} by a vector use {sugar.expands_to}(g, {sugar.into}=v)"
            elif got == BOOL and want in (FLOAT, INT, VECTOR):
                hint = f"a bool is not a number: for '{inp.name}' choose a value with switch(condition, a, b)"
            elif want == BOOL and got in (FLOAT, INT):
                hint = "compare to get a bool, e.g. n > 0"
            elif hint is None:
                hint = f"'{inp.name}' takes {'a ' if not isinstance(want, GeometryType) else ''}{want}"
            self.diags.error("PCG020", f"argument '{inp.name}' of {fname} expects {want}, got {op.type}", span, hint)
            return None
        if inp.angle:
            op = self.builder.radians(op, span)
        if want == FLOAT and op.is_const and op.type == INT and not keep_int:
            op = const(float(op.value))  # type: ignore[arg-type]
        return op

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
            return self.builder.node(node, fitted, attrs, e.span)
        if not isinstance(e, ast.Call):
            e = ast.Call(fname, (), (), span=e.span, func_span=e.span)
        keep_int = node.int_closed and all(o.type == INT for o in ops)  # abs(-3) stays an int
        checked = self._check_inputs(fname, node.inputs, ops, list(exprs), e, keep_int)
        if checked is None:
            return None
        for i in misplaced_fields(node, [o.type for o in checked], full_attrs(node, attrs)):
            sub = exprs[i]
            self._misplaced_field(fname, node, node.inputs[i], checked[i], sub.span if sub is not None else e.span)
            return None
        return self.builder.node(node, checked, attrs, e.span)

    def _misplaced_field(self, fname: str, node: NodeDef, inp: In, op: Op, span: Span) -> None:
        """PCG027: a field (a value per element) where the node needs one value."""
        source = _field_source(op)
        if node.name == "switch":
            why = "a switch between shapes picks one shape for the whole geometry, so its condition is one bool"
            hint = "to keep some elements only, use delete(geometry, selection=…)"
        else:
            why = f"'{inp.name}' of {fname} is one value for the whole node"
            per_element = [i.name for i in node.inputs if i.field]
            hint = "give a number or a parameter" + (
                f"; {fname} takes a value per element in {', '.join(per_element)}"
                if per_element
                else "; to vary copies, instance(points, shape, rotation=…, scale=…) takes fields"
            )
        self.diags.error(
            "PCG027",
            f"{why}, but this {op.type} has a value per element ({source})",
            span,
            hint,
        )


def _field_source(op: Op) -> str:
    """What makes `op` a field, for the message: the field inputs it is computed from."""
    names = sorted({o.name for o in toposort([op]) if o.name in table.FIELD_INPUTS or o.name.startswith("random")})
    return "from " + " and ".join(f"`{n}`" for n in names) if names else "a field"


def _pick(candidates: Sequence[NodeDef], args: list[_Arg], kwargs: dict[str, tuple[ast.Keyword, _Arg]]) -> NodeDef:
    # Overloads (abs, min, lerp…) come float-first; a vector operand selects the vector form.
    if len(candidates) == 1:
        return candidates[0]
    types = [single(a.op.type) for a in args if a.op is not None]
    types += [single(v.op.type) for _, v in kwargs.values() if v.op is not None]
    if VECTOR in types:
        for c in candidates:
            if any(i.type == VECTOR for i in c.inputs):
                return c
    return candidates[0]


def _left_out(inp: In) -> Op | None:
    """The operand of an input the call leaves out: its default, nothing for an optional geometry,
    or None when it is required."""
    if inp.implicit is not None:  # Random Value's ID: the index, unless given
        return build_node(inp.implicit, [])
    if inp.default is not None:
        return const(inp.default, inp.type if isinstance(inp.type, ScalarType) and inp.type != ANY else None)
    return empty() if inp.optional_geometry else None


def _is_option_literal(e: ast.Expr) -> bool:
    return isinstance(e, ast.String)
