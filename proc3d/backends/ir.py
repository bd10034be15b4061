"""Target `ir`: the IR text after every pass, with parameters baked. For looking, diffing and tests."""

from __future__ import annotations

from proc3d.backends import Target
from proc3d.ir.core import Program
from proc3d.ir.text import print_program


def emit(program: Program) -> str:
    return print_program(program)


TARGET = Target(
    name="ir",
    description="the IR text format, parameters baked (see docs/language.md, 'IR text')",
    extension=".pcgir",
    baked=True,
    native=frozenset(),
    emit=emit,
)
