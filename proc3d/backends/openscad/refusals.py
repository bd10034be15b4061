"""What OpenSCAD cannot express: the error a writer raises on a node it refuses, the hints those
errors carry, and the PCG340 diagnostics they become (one per refused node; nothing is written)."""

from __future__ import annotations

from collections.abc import Mapping

from proc3d.diagnostics import Diagnostics, PCGError, Span
from proc3d.ir.core import Op, Program


class UnsupportedError(Exception):
    """A node the target cannot express; becomes PCG340."""

    def __init__(self, op: Op, what: str, hint: str) -> None:
        super().__init__(what)
        self.op, self.what, self.hint = op, what, hint


HINTS = {
    "surface": "OpenSCAD models are solids: give the surface a thickness (extrude it, fill the caps)",
    "flat": "extrude faces that lie in the XY plane, and turn them in place afterwards",
    "sweep": "sweep a closed flat profile along curve_line segments or a curve_circle",
    "points": "instance on a line, grid, circle, curve, or a transform or join of those",
    "curve": "a curve here must be built from rectangle, curve_circle, curve_line and fillet",
    "faces": "extrude fills of curves, grids and filled circles",
    "ico": "write the subdivisions as a number; OpenSCAD bakes the icosphere into a polyhedron",
}


def refused(program: Program, errors: Mapping[Op, UnsupportedError], order: Mapping[Op, int]) -> PCGError:
    """The PCG340 diagnostics of every refused node, in program order."""
    d = Diagnostics(program.source)
    for op, err in sorted(errors.items(), key=lambda kv: order.get(kv[0], 0)):
        d.error("PCG340", f"target openscad cannot express {err.what}", _span(program, op), err.hint or None)
    return PCGError(d.sorted(), program.source)


def _span(program: Program, op: Op) -> Span | None:
    # Ops made by lowering carry no span of their own: take the nearest written one below.
    stack, seen = [op], set()
    while stack:
        o = stack.pop()
        if o in program.spans:
            return program.spans[o]
        if o not in seen:
            seen.add(o)
            stack += o.operands
    return program.spans.get(program.output)
