"""The reference evaluator's kernel for each geometry node of the table, keyed by node name.

A kernel takes the node's operand values in the table's input order (numbers, vectors, geometry)
and its options. Value nodes (math, logic, vectors) need no kernel: the table's `fold` functions
compute them. `tests/test_evaluate.py` checks that every geometry node has a kernel or a lowering.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from proc3d.geometry import operations as ops
from proc3d.geometry import primitives as prim
from proc3d.geometry.budget import NOTHING, Size, counts, curve_points, joined, realized, shallow
from proc3d.geometry.data import GeometrySet, Mesh
from proc3d.geometry.topology import ValueCache, bounded_cache

Kernel = Callable[[list[Any], Mapping[str, Any]], GeometrySet]


@bounded_cache(512)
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
    # Blender builds the icosphere from |radius| (measured): a negative one is not mirrored.
    "ico_sphere": lambda a, o: _scaled("ico_sphere", (abs(a[0]),) * 3, _ico_level(a[1])),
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


def _ico_level(subdivisions: int) -> int:
    return min(max(subdivisions, 1), 10)  # Blender's own bounds for Subdivisions


def _cube_size(nx: int, ny: int, nz: int) -> Size:
    inner = max(nx - 2, 0) * max(ny - 2, 0) * max(nz - 2, 0)
    faces = 2 * ((nx - 1) * (ny - 1) + (ny - 1) * (nz - 1) + (nx - 1) * (nz - 1))
    return Size(nx * ny * nz - inner, faces, 4 * faces)


def _cone_size(n: int, side: int, fill_segments: int) -> Size:
    faces = n * (side + 2 * fill_segments) + 2
    return Size(n * (side + 2 * fill_segments + 1) + 2, faces, 4 * faces)


def _sweep_size(curve: GeometrySet, profile: GeometrySet) -> Size:
    path, prof = curve_points(curve), curve_points(profile)
    if not prof:
        return Size(sum(path))
    n = sum(path) * sum(prof)
    return Size(n, n + 2 * len(path) * len(prof), 4 * n + 2 * len(path) * sum(prof))


def _extrude_size(geo: GeometrySet) -> Size:
    s = shallow(geo)
    return Size(2 * s.vertices, s.faces + s.corners, 5 * s.corners)


def _boolean_size(a: GeometrySet, b: GeometrySet) -> Size:
    # manifold3d triangulates both operands; the result rarely exceeds twice their triangles.
    tris = sum(max(shallow(g).corners - 2 * shallow(g).faces, 0) for g in (a, b))
    return Size(2 * (shallow(a).vertices + shallow(b).vertices), 2 * tris, 6 * tris)


def _grid_size(nx: int, ny: int) -> Size:
    faces = max(nx - 1, 0) * max(ny - 1, 0)
    return Size(nx * ny, faces, 4 * faces)


# What each kernel is about to allocate, from its arguments alone (after the range policies): the
# budget (proc3d.geometry.budget) adds it up before the kernel runs. Upper bounds, close to exact.
ESTIMATES: dict[str, Callable[[list[Any]], Size]] = {
    "cube": lambda a: _cube_size(a[1], a[2], a[3]),
    "cylinder": lambda a: _cone_size(a[2], a[3], a[4]),
    "cone": lambda a: _cone_size(a[3], a[4], a[5]),
    "uv_sphere": lambda a: Size(a[1] * (a[2] - 1) + 2, a[1] * a[2], 4 * a[1] * a[2]),
    "ico_sphere": lambda a: Size(10 * 4 ** (_ico_level(a[1]) - 1) + 2, 20 * 4 ** (_ico_level(a[1]) - 1)),
    "grid": lambda a: _grid_size(a[2], a[3]),
    "circle": lambda a: Size(a[1] + 1, a[1], 3 * a[1]),
    "line": lambda a: Size(max(a[0], 0)),
    "rectangle": lambda a: Size(4),
    "curve_circle": lambda a: Size(a[1]),
    "curve_line": lambda a: Size(2),
    "transform": lambda a: Size(counts(a[0])[0]),  # new positions; faces are shared
    "join": lambda a: joined(a),
    "switch": lambda a: NOTHING,
    "instance": lambda a: Size(shallow(GeometrySet(a[0].mesh, a[0].curves)).vertices),  # a transform per point
    "realize": lambda a: realized(a[0]),
    "extrude": lambda a: _extrude_size(a[0]),
    "fillet": lambda a: Size(sum(curve_points(a[0])) * (max(a[2], 0) + 1)),
    "fill": lambda a: Size(sum(curve_points(a[0])), sum(curve_points(a[0])), 3 * sum(curve_points(a[0]))),
    "curve_to_mesh": lambda a: _sweep_size(a[0], a[1]),
    "boolean": lambda a: _boolean_size(a[0], a[1]),
    "flip_faces": lambda a: Size(0, shallow(a[0]).faces, shallow(a[0]).corners),
}
