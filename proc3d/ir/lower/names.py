"""Name resolution: what each name of a program means where it is used, and what a misspelt one
was meant to be. One module-wide scope: a name is defined once, before its first use."""

from __future__ import annotations

from collections.abc import Sequence

from proc3d.diagnostics import Diagnostics, NameIndex, Span
from proc3d.ir import mistakes, table
from proc3d.ir.build import node
from proc3d.ir.core import Op, const, toposort
from proc3d.lang import ast

_NODE_NAMES = NameIndex([*table.FUNCTIONS, *table.SUGARS])
_CONSTANT_NAMES = NameIndex([*table.CONSTANTS, *table.FIELD_INPUTS])


class Scope:
    def __init__(self, diags: Diagnostics, statements: Sequence[ast.Stmt]) -> None:
        self.diags = diags
        self.env: dict[str, Op | None] = {}  # defined so far: None when its definition failed
        self.defined_at: dict[str, Span] = {}
        self.later: dict[str, Span] = {}  # every name the module defines, where it first does
        self.referenced: set[str] = set()
        self._index: NameIndex | None = None
        for stmt in statements:
            if isinstance(stmt, ast.Param | ast.Assign):
                self.later.setdefault(stmt.name, stmt.name_span)

    def _names(self) -> NameIndex:
        # Every name the module defines, indexed once; a lookup keeps those defined so far.
        if self._index is None:
            self._index = NameIndex(self.later)
        return self._index

    def define(self, stmt: ast.Param | ast.Assign) -> bool:
        first = self.defined_at.get(stmt.name)
        if first is not None:
            self.diags.error(
                "PCG014",
                f"'{stmt.name}' is defined twice (first on line {first.line})",
                stmt.name_span,
                "each name is defined once; pick another name for this one",
            )
            return False
        self.defined_at[stmt.name] = stmt.name_span
        return True

    def lookup(self, e: ast.Name) -> Op | None:
        """The value a name stands for, or None (reported) when it has none here."""
        if e.id in self.env:
            self.referenced.add(e.id)
            return self.env[e.id]
        if e.id in self.later:
            where = self.later[e.id]
            self.diags.error(
                "PCG011",
                f"'{e.id}' is used before its definition on line {where.line}",
                e.span,
                f"move the definition of '{e.id}' above this line",
            )
            return None
        if e.id in table.CONSTANTS:  # only where the program does not define the name itself
            return const(table.CONSTANTS[e.id][0])
        if e.id in table.FIELD_INPUTS:  # likewise: `index` means the field only where not defined
            return node(e.id, [])
        if e.id in table.FUNCTIONS or e.id in table.SUGARS:
            self.diags.error(
                "PCG010",
                f"'{e.id}' is a node, not a value",
                e.span,
                f"call it: {e.id}(…)",
            )
            return None
        hint = (
            self._names().suggest(e.id, self.env)
            or _CONSTANT_NAMES.suggest(e.id)
            or "define it above with `name = …` or `in name = default`"
        )
        self.diags.error("PCG010", f"unknown name '{e.id}'", e.span, hint)
        return None

    def unknown_node(self, e: ast.Call) -> None:
        """Report a call of a name that is no node: a value, or a node misspelt."""
        if e.func in self.env or e.func in self.later:
            self.diags.error("PCG012", f"'{e.func}' is a value, not a node", e.func_span, f"use it by name: {e.func}")
        elif e.func in table.FIELD_INPUTS or e.func in table.CONSTANTS:
            what = "a field input" if e.func in table.FIELD_INPUTS else "a constant"
            hint = f"write it as a name: {e.func}"
            self.diags.error("PCG012", f"'{e.func}' is {what}, not a node", e.func_span, hint)
        else:
            hint = (
                mistakes.node_hint(e.func) or _NODE_NAMES.suggest(e.func) or "see docs/nodes.md for the list of nodes"
            )
            self.diags.error("PCG012", f"unknown node '{e.func}'", e.func_span, hint)

    def warn_unused(self, statements: Sequence[ast.Stmt], out: Op) -> None:
        live = set(toposort([out]))
        for stmt in statements:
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
