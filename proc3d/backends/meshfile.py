"""Targets `obj`, `stl` and `ply`: the reference evaluator's mesh, baked at the given parameters.

trimesh writes the files (imported only here). Polygons are fan-triangulated first, which is exact
for the convex faces the primitives, fills of convex outlines and sweeps make; a non-convex n-gon
(a fill of a star-shaped curve) would need a real triangulator.
"""

from __future__ import annotations

from proc3d.backends import Target
from proc3d.backends.support import evaluated
from proc3d.geometry.evaluate import evaluate
from proc3d.ir.core import Program
from proc3d.optional import require


def _export(program: Program, file_type: str) -> bytes:
    require("trimesh", f"the {file_type} target", source=program.source)  # before the evaluation's work
    mesh = evaluate(program).to_trimesh()
    data = mesh.export(file_type=file_type)  # type: ignore[attr-defined]
    return data.encode("utf-8") if isinstance(data, str) else bytes(data)


def _target(name: str, description: str) -> Target:
    return Target(
        name=name,
        description=description,
        extension=f".{name}",
        baked=True,
        native=frozenset(),
        emit=lambda program: _export(program, name),
        supports=evaluated,
    )


OBJ = _target("obj", "Wavefront OBJ of the evaluated mesh (triangulated), baked at --set values")
STL = _target("stl", "binary STL of the evaluated mesh, baked at --set values")
PLY = _target("ply", "binary PLY of the evaluated mesh (triangulated), baked at --set values")
