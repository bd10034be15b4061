"""The reference evaluator's kernel for each geometry node of the table, keyed by node name.

A kernel takes the node's operand values in the table's input order (numbers, vectors, geometry)
and its options. Value nodes (math, logic, vectors) need no kernel: the table's `fold` functions
compute them. `tests/test_evaluate.py` checks that every geometry node has a kernel or a lowering.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from proc3d.geometry import operations as ops
from proc3d.geometry import primitives as prim
from proc3d.geometry.data import GeometrySet, Mesh
from proc3d.geometry.topology import ValueCache

Kernel = Callable[[list[Any], Mapping[str, Any]], GeometrySet]


class NotEvaluableError(Exception):
    """A node the reference evaluator cannot compute (yet); carries the node name."""


@functools.lru_cache(maxsize=512)
def _unit(name: str, *topology: Any) -> Mesh:
    """A primitive at unit size: its faces are shared by every size made from it."""
    makers: dict[str, Callable[..., GeometrySet]] = {
        "cube": lambda nx, ny, nz: prim.cube((1.0, 1.0, 1.0), nx, ny, nz),
        "cylinder": lambda n, side, fs, fill: prim.cone(1.0, 1.0, 1.0, n, side, fs, fill, -0.5),
        "uv_sphere": lambda seg, rings: prim.uv_sphere(1.0, seg, rings),
        "ico_sphere": lambda sub: prim.ico_sphere(1.0, sub),
        "grid": lambda nx, ny: prim.grid(1.0, 1.0, nx, ny),
        "circle": lambda n, fill: prim.circle(1.0, n, fill),
    }
    mesh: Mesh | None = makers[name](*topology).mesh
    assert mesh is not None
    return mesh


_TOPOLOGY = ValueCache()


def _interned(geo: GeometrySet) -> GeometrySet:
    # A cone's positions are not linear in one size, so it is rebuilt; interning its faces still lets
    # everything downstream reuse its own cached topology.
    m = geo.mesh
    if m is None:
        return geo
    sizes, corners, edges, parts = _TOPOLOGY.intern((m.face_sizes, m.corners, m.edges, m.face_part))
    return GeometrySet(mesh=Mesh(m.vertices, sizes, corners, edges, parts, m.parts))


def _scaled(name: str, scale: tuple[float, float, float], *topology: Any) -> GeometrySet:
    # Positions of these primitives are linear in their sizes: scale the cached unit shape.
    unit = _unit(name, *topology)
    return GeometrySet(mesh=unit.with_vertices(unit.vertices * np.asarray(scale, dtype=np.float64)))


def _cylinder(a: Sequence[Any], fill: str) -> GeometrySet:
    if a[0] == 0:  # radius 0: not the unit cylinder scaled flat, but Blender's line down the axis
        return prim.cone(0.0, 0.0, a[1], a[2], a[3], a[4], fill, -a[1] / 2)
    return _scaled("cylinder", (a[0], a[0], a[1]), a[2], a[3], a[4], fill)


KERNELS: dict[str, Kernel] = {
    "cube": lambda a, o: _scaled("cube", a[0], a[1], a[2], a[3]),
    "cylinder": lambda a, o: _cylinder(a, str(o["fill"])),
    # Blender 5.0's cone stands on the XY plane: from z = 0 up to z = depth.
    "cone": lambda a, o: _interned(prim.cone(a[1], a[0], a[2], a[3], a[4], a[5], str(o["fill"]), 0.0)),
    "uv_sphere": lambda a, o: _scaled("uv_sphere", (a[0], a[0], a[0]), a[1], a[2]),
    "ico_sphere": lambda a, o: _scaled("ico_sphere", (a[0], a[0], a[0]), a[1]),
    "grid": lambda a, o: _scaled("grid", (a[0], a[1], 1.0), a[2], a[3]),
    "circle": lambda a, o: _scaled("circle", (a[0], a[0], 1.0), a[1], str(o["fill"])),
    "line": lambda a, o: prim.line(a[0], a[1], a[2]),
    "rectangle": lambda a, o: prim.rectangle(a[0], a[1]),
    "curve_circle": lambda a, o: prim.curve_circle(a[0], a[1]),
    "curve_line": lambda a, o: prim.curve_line(a[0], a[1]),
    "transform": lambda a, o: ops.transform(a[0], a[1], a[2], a[3]),
    "join": lambda a, o: ops.join(list(a)),
    "switch": lambda a, o: a[1] if a[0] else a[2],
    "instance": lambda a, o: ops.instance(a[0], a[1], a[2], a[3]),
    "realize": lambda a, o: ops.realize(a[0]),
    "extrude": lambda a, o: ops.extrude(a[0], a[1], a[2]),
    "fillet": lambda a, o: ops.fillet(a[0], a[1], a[2], a[3]),
    "fill": lambda a, o: ops.fill(a[0], str(o["mode"])),
    "curve_to_mesh": lambda a, o: ops.curve_to_mesh(a[0], a[1], a[2]),
    "boolean": lambda a, o: ops.boolean(a[0], a[1], str(o["operation"])),
    "flip_faces": lambda a, o: ops.flip_faces(a[0]),
}


def size(geo: GeometrySet) -> int:
    """Vertices plus curve points once everything is realized (no arrays are touched)."""
    n = len(geo.mesh.vertices) if geo.mesh is not None else 0
    if geo.curves is not None:
        n += sum(len(s.points) for s in geo.curves.splines)
    return n + sum(len(i.transforms) * size(i.geometry) for i in geo.instances)


def _points(geo: GeometrySet) -> int:
    return size(GeometrySet(geo.mesh, geo.curves))


# The number of vertices (or curve points) a kernel is about to make, from its arguments alone:
# checked against the evaluator's limit before the kernel allocates anything.
SIZES: dict[str, Callable[[list[Any]], int]] = {
    "cube": lambda a: a[1] * a[2] * a[3],
    "cylinder": lambda a: a[2] * (a[3] + 2 * a[4] + 1) + 2,
    "cone": lambda a: a[3] * (a[4] + 2 * a[5] + 1) + 2,
    "uv_sphere": lambda a: a[1] * a[2] + 2,
    "ico_sphere": lambda a: 10 * 4 ** (max(a[1], 1) - 1) + 2,
    "grid": lambda a: a[2] * a[3],
    "circle": lambda a: a[1] + 1,
    "line": lambda a: max(a[0], 0),
    "rectangle": lambda a: 4,
    "curve_circle": lambda a: a[1],
    "curve_line": lambda a: 2,
    "instance": lambda a: _points(a[0]) * size(a[1]),
    "realize": lambda a: size(a[0]),
    "extrude": lambda a: 2 * size(a[0]),
    "fillet": lambda a: size(a[0]) * (a[2] + 1),
    "fill": lambda a: size(a[0]),
    "curve_to_mesh": lambda a: size(a[0]) * max(size(a[1]), 1),
    "boolean": lambda a: 2 * (size(a[0]) + size(a[1])),
}
