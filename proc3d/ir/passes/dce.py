"""Pass `dce`: dead-code elimination. Keeps the ops the output depends on; parameters stay exposed."""

from __future__ import annotations

from proc3d.ir.core import Program

NAME = "dce"


def run(program: Program) -> Program:
    live = program.live()
    keep = set(live)
    return program.with_(
        body=live,
        names={op: n for op, n in program.names.items() if op in keep},
        spans={op: s for op, s in program.spans.items() if op in keep},
    )
