"""A target's walk over a program, with dispatch by node (sqlglot's Generator, on the IR).

`Generator.run` visits each op of the program once, operands before users, and hands it to the
method named after its node — `node_switch` for a `switch`, `node_vector_add` for `vector.add` —
or, when the target has none, to `default`, which most nodes of a parametric target share. A
target subclasses it and overrides only the nodes it says differently.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Generic, TypeVar

from proc3d.ir.core import Op, Program

R = TypeVar("R")


class Generator(Generic[R]):
    def __init__(self, program: Program) -> None:
        self.program = program
        self.results: dict[Op, R] = {}

    def run(self) -> dict[Op, R]:
        """Every op of the body (a legalized, dead-code-free program's body is what it uses), in order."""
        for op in self.program.body:
            self.results[op] = self.visit(op)
        return self.results

    def visit(self, op: Op) -> R:
        return self.method(op.name)(op)

    def method(self, name: str) -> Callable[[Op], R]:
        found: Callable[[Op], R] | None = getattr(self, "node_" + name.replace(".", "_"), None)
        return found if found is not None else self.default

    def default(self, op: Op) -> R:
        raise NotImplementedError(f"{type(self).__name__} has no rule for '{op.name}'")
