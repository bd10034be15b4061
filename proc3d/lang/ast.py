"""The PCG abstract syntax tree: plain frozen dataclasses, each carrying its source span."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from proc3d.diagnostics import Span


@dataclass(frozen=True)
class Node:
    span: Span = field(compare=False, repr=False, kw_only=True)


# ── expressions ──────────────────────────────────────────────────────────────────────────────


@dataclass(frozen=True)
class Number(Node):
    text: str  # the lexeme as written; the formatter keeps it

    @property
    def is_int(self) -> bool:
        return not any(c in self.text for c in ".eE")

    @property
    def value(self) -> int | float:
        if self.is_int:
            # Python refuses to convert more than 4,300 digits; such a literal is beyond every range
            # anyway (the lowering reports it, PCG026), so it reads as infinity instead of crashing.
            return int(self.text) if len(self.text) <= 4000 else math.inf
        return float(self.text)


@dataclass(frozen=True)
class Bool(Node):
    value: bool


@dataclass(frozen=True)
class String(Node):
    value: str  # unescaped


@dataclass(frozen=True)
class Name(Node):
    id: str


@dataclass(frozen=True)
class Vector(Node):
    x: Expr
    y: Expr
    z: Expr


@dataclass(frozen=True)
class Keyword(Node):
    name: str
    value: Expr


@dataclass(frozen=True)
class Call(Node):
    func: str
    args: tuple[Expr, ...]
    kwargs: tuple[Keyword, ...]
    func_span: Span = field(compare=False, repr=False, kw_only=True)


@dataclass(frozen=True)
class Pipe(Node):
    """`left |> target`: target is a Call whose first input is `left` (kept apart for the formatter)."""

    left: Expr
    target: Call
    bare: bool  # `|> fill` written without parentheses


@dataclass(frozen=True)
class BinOp(Node):
    op: str  # + - * / % ** and or == != < <= > >=
    left: Expr
    right: Expr


@dataclass(frozen=True)
class UnaryOp(Node):
    op: str  # - not
    operand: Expr


@dataclass(frozen=True)
class Attr(Node):
    value: Expr
    name: str
    name_span: Span = field(compare=False, repr=False, kw_only=True)


Expr = Number | Bool | String | Name | Vector | Call | Pipe | BinOp | UnaryOp | Attr


# ── statements ───────────────────────────────────────────────────────────────────────────────


@dataclass(frozen=True)
class Param(Node):
    name: str
    default: Expr
    range: tuple[Expr, Expr] | None
    label: String | None
    description: String | None
    group: str | None
    name_span: Span = field(compare=False, repr=False, kw_only=True)


@dataclass(frozen=True)
class Assign(Node):
    name: str
    value: Expr
    name_span: Span = field(compare=False, repr=False, kw_only=True)


@dataclass(frozen=True)
class Output(Node):
    value: Expr


Stmt = Param | Assign | Output


@dataclass(frozen=True)
class Comment:
    line: int
    col: int
    text: str  # including the leading '#'


@dataclass(frozen=True)
class Module:
    statements: tuple[Stmt, ...]
    comments: tuple[Comment, ...] = field(default=(), compare=False)
    filename: str = field(default="<input>", compare=False)
