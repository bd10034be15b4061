"""What OpenSCAD cannot express: the error a writer raises on a node it refuses and the hints those
errors carry. The writer walks on after one, so `supports_in` (the target's contract, checked by
proc3d.backends.support before it emits) gets every refusal of the program at once, each as the
same PCG340 the other targets give."""

from __future__ import annotations

from proc3d.ir.core import Op


class UnsupportedError(Exception):
    """A node the target cannot express: `why` completes "target openscad cannot express 'node': …".
    `role` is set when an input cannot be the curve, faces or points its user needs: the refusal
    is then the user's (`used_by`), the node that cannot be written."""

    def __init__(self, op: Op, why: str, hint: str, bakeable: bool = True, role: str = "") -> None:
        super().__init__(why)
        self.op, self.why, self.hint, self.bakeable, self.role = op, why, hint, bakeable, role

    def used_by(self, user: Op) -> UnsupportedError:
        why = ROLES[self.role].format(node=self.op.name)
        return UnsupportedError(user, why, self.hint, bakeable=user.name != "extrude")


HINTS = {
    "surface": "OpenSCAD models are solids: give the surface a thickness (extrude it, fill the caps)",
    "flat": "extrude faces that lie in the XY plane, and turn them in place afterwards",
    "sweep": "sweep a closed flat profile along curve_line segments or a curve_circle",
    "points": "instance on a line, grid, circle, curve, or a transform or join of those",
    "curve": "a curve here must be built from rectangle, curve_circle, curve_line and fillet",
    "faces": "extrude fills of curves, grids and filled circles",
    "hull": "hull solids (a cube, a sphere, an extrusion), or take the hull of points in Blender",
    "statement": "--unsupported warn bakes it where its inputs are constant (docs/targets.md: what OpenSCAD writes)",
    "ico": "write the subdivisions as a number; OpenSCAD bakes the icosphere into a polyhedron",
    "copies": "change the copies of each instance node before joining them",
}

# Why a user of an input in each role is refused, the input's node named.
ROLES = {
    "curve": "a curve it takes comes from '{node}', which OpenSCAD cannot hold as a curve",
    "faces": "its faces come from '{node}', and OpenSCAD extrudes only fills, grids and filled circles",
    "points": "it instances on the points of '{node}', which OpenSCAD has only for lines, grids, circles and curves",
    "copies": "its copies come from '{node}', and OpenSCAD changes the copies of one instance node at a time",
}
