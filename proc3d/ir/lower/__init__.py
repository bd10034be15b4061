"""AST → IR. Resolves names, binds arguments, type-checks against the node table, builds ops.

One module a job: `driver` walks statements and expressions, `names` resolves names, `calls` binds
a call's arguments to its node (`hints` for the help when they do not bind), `params` reads `in`
statements, `literals` their values, and `ops` builds the typed ops.
"""

from __future__ import annotations

from proc3d.ir.lower.driver import _ARITH, Lowerer, lower, program_name

__all__ = ["_ARITH", "Lowerer", "lower", "program_name"]
