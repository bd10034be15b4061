"""The reference evaluator's kernel for each geometry node of the table.

A kernel is registered once, with `@kernel(node, size=...)`: the function that makes the node's
geometry and the estimate of what it is about to allocate, which the budget
(`proc3d.geometry.budget`) adds up before the kernel runs. Both read the operand values by input
name (`a.radius`, through the entry's `bind`) and the kernel also gets the options. Value nodes
(math, logic, vectors) need no kernel: the table's `fold` functions compute them.
`tests/test_evaluate.py` checks that every geometry node has a kernel or a lowering.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from proc3d.geometry import curve_sampling as sampling
from proc3d.geometry import fields, mesh_ops
from proc3d.geometry import operations as ops
from proc3d.geometry import primitives as prim
from proc3d.geometry.budget import NOTHING, Size, counts, curve_points, joined, realized, shallow
from proc3d.geometry.data import GeometrySet, Mesh
from proc3d.geometry.topology import ValueCache, bounded_cache
from proc3d.ir.schema import NodeDef
from proc3d.ir.table import NODES

Make = Callable[[Any, Mapping[str, Any]], GeometrySet]  # (operands by name, options) -> geometry
Estimate = Callable[[Any], Size]  # operands by name -> an upper bound of what the kernel allocates


@dataclass(frozen=True)
class Kernel:
    node: NodeDef
    make: Make
    size: Estimate


KERNELS: dict[str, Kernel] = {}


def kernel(name: str, size: Estimate) -> Callable[[Make], Make]:
    """Registers the decorated function as the kernel of table node `name`, with its size estimate."""

    def register(make: Make) -> Make:
        assert name in NODES and name not in KERNELS, name
        KERNELS[name] = Kernel(NODES[name], make, size)
        return make

    return register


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


def _ico_level(subdivisions: int) -> int:
    return min(max(subdivisions, 1), 10)  # Blender's own bounds for Subdivisions


def _cube_size(nx: int, ny: int, nz: int) -> Size:
    inner = max(nx - 2, 0) * max(ny - 2, 0) * max(nz - 2, 0)
    faces = 2 * ((nx - 1) * (ny - 1) + (ny - 1) * (nz - 1) + (nx - 1) * (nz - 1))
    return Size(nx * ny * nz - inner, faces, 4 * faces)


def _cone_size(n: int, side: int, fill_segments: int) -> Size:
    faces = n * (side + 2 * fill_segments) + 2
    return Size(n * (side + 2 * fill_segments + 1) + 2, faces, 4 * faces)


def _grid_size(nx: int, ny: int) -> Size:
    faces = max(nx - 1, 0) * max(ny - 1, 0)
    return Size(nx * ny, faces, 4 * faces)


# ── primitives ────────────────────────────────────────────────────────────────────────────────


@kernel("cube", size=lambda a: _cube_size(a.vertices_x, a.vertices_y, a.vertices_z))
def _cube(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return _scaled("cube", a.size, a.vertices_x, a.vertices_y, a.vertices_z)


@kernel("cylinder", size=lambda a: _cone_size(a.vertices, a.side_segments, a.fill_segments))
def _cylinder(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    topology = (a.vertices, a.side_segments, a.fill_segments, str(o["fill"]))
    if a.radius == 0:  # not the unit cylinder scaled flat, but Blender's line down the axis
        return prim.cone(0.0, 0.0, a.depth, *topology, -a.depth / 2)
    return _scaled("cylinder", (a.radius, a.radius, a.depth), *topology)


@kernel("cone", size=lambda a: _cone_size(a.vertices, a.side_segments, a.fill_segments))
def _cone(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    # Blender 5.0's cone stands on the XY plane: from z = 0 up to z = depth.
    topology = (a.vertices, a.side_segments, a.fill_segments, str(o["fill"]))
    return _interned(prim.cone(a.radius_top, a.radius_bottom, a.depth, *topology, 0.0))


@kernel(
    "uv_sphere", size=lambda a: Size(a.segments * (a.rings - 1) + 2, a.segments * a.rings, 4 * a.segments * a.rings)
)
def _uv_sphere(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return _scaled("uv_sphere", (a.radius,) * 3, a.segments, a.rings)


@kernel(
    "ico_sphere",
    size=lambda a: Size(10 * 4 ** (_ico_level(a.subdivisions) - 1) + 2, 20 * 4 ** (_ico_level(a.subdivisions) - 1)),
)
def _ico_sphere(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    # Blender builds the icosphere from |radius| (measured): a negative one is not mirrored.
    return _scaled("ico_sphere", (abs(a.radius),) * 3, _ico_level(a.subdivisions))


@kernel("grid", size=lambda a: _grid_size(a.vertices_x, a.vertices_y))
def _grid(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return _scaled("grid", (a.size_x, a.size_y, 1.0), a.vertices_x, a.vertices_y)


@kernel("circle", size=lambda a: Size(a.vertices + 1, a.vertices, 3 * a.vertices))
def _circle(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return _scaled("circle", (a.radius, a.radius, 1.0), a.vertices, str(o["fill"]))


@kernel("line", size=lambda a: Size(max(a.count, 0)))
def _line(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return prim.line(a.count, a.start, a.offset)


@kernel("rectangle", size=lambda a: Size(4))
def _rectangle(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return prim.rectangle(a.width, a.height)


@kernel("curve_circle", size=lambda a: Size(a.resolution))
def _curve_circle(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return prim.curve_circle(a.radius, a.resolution)


@kernel("arc", size=lambda a: Size(a.resolution + 1))
def _arc(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return prim.arc(a.radius, a.start_angle, a.sweep_angle, a.resolution, a.connect_center, a.invert)


@kernel("curve_line", size=lambda a: Size(2))
def _curve_line(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return prim.curve_line(a.start, a.end)


# ── geometry operations ───────────────────────────────────────────────────────────────────────


@kernel("transform", size=lambda a: Size(counts(a.geometry)[0]))  # new positions; faces are shared
def _transform(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return ops.transform(a.geometry, a.translation, a.rotation, a.scale)


@kernel("join", size=lambda a: joined(a.geometry))
def _join(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return ops.join(list(a.geometry))


@kernel("switch", size=lambda a: NOTHING)
def _switch(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return a.on_true if a.condition else a.on_false  # type: ignore[no-any-return]


# A transform per point.
@kernel("instance", size=lambda a: Size(shallow(GeometrySet(a.points.mesh, a.points.curves)).vertices))
def _instance(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return ops.instance(a.points, a.instance, a.rotation, a.scale, a.selection)


@kernel("realize", size=lambda a: realized(a.geometry))
def _realize(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return ops.realize(a.geometry)


def _extrude_size(geo: GeometrySet) -> Size:
    s = shallow(geo)
    return Size(2 * s.vertices, s.faces + s.corners, 5 * s.corners)


@kernel("extrude", size=lambda a: _extrude_size(a.mesh))
def _extrude(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return ops.extrude(a.mesh, a.height, a.individual)


@kernel("fillet", size=lambda a: Size(sum(curve_points(a.curve)) * (max(a.count, 0) + 1)))
def _fillet(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return ops.fillet(a.curve, a.radius, a.count, a.limit_radius)


def _fill_size(curve: GeometrySet) -> Size:
    n = sum(curve_points(curve))
    return Size(n, n, 3 * n)


@kernel("fill", size=lambda a: _fill_size(a.curve))
def _fill(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return ops.fill(a.curve, str(o["mode"]))


def _sweep_size(curve: GeometrySet, profile: GeometrySet) -> Size:
    path, prof = curve_points(curve), curve_points(profile)
    if not prof:
        return Size(sum(path))
    n = sum(path) * sum(prof)
    return Size(n, n + 2 * len(path) * len(prof), 4 * n + 2 * len(path) * sum(prof))


@kernel("curve_to_mesh", size=lambda a: _sweep_size(a.curve, a.profile))
def _curve_to_mesh(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return ops.curve_to_mesh(a.curve, a.profile, a.fill_caps)


def _boolean_size(a: GeometrySet, b: GeometrySet) -> Size:
    # manifold3d triangulates both operands; the result rarely exceeds twice their triangles.
    tris = sum(max(shallow(g).corners - 2 * shallow(g).faces, 0) for g in (a, b))
    return Size(2 * (shallow(a).vertices + shallow(b).vertices), 2 * tris, 6 * tris)


@kernel("boolean", size=lambda a: _boolean_size(a.a, a.b))
def _boolean(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return ops.boolean(a.a, a.b, str(o["operation"]))


@kernel("flip_faces", size=lambda a: Size(0, shallow(a.mesh).faces, shallow(a.mesh).corners))
def _flip_faces(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return ops.flip_faces(a.mesh)


# Fields: evaluated on the elements of the node's own geometry.
@kernel("set_position", size=lambda a: shallow(a.geometry))
def _set_position(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return ops.set_position(a.geometry, a.selection, a.position, a.offset)


@kernel("set_curve_radius", size=lambda a: shallow(a.curve))
def _set_curve_radius(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return ops.set_curve_radius(a.curve, a.selection, a.radius)


@kernel("translate_instances", size=lambda a: NOTHING)
def _translate_instances(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return ops.change_instances(
        a.instances,
        a.selection,
        lambda d, m: ops.translations(fields.values(a.translation, d, "vector")),
        a.local_space,
    )


@kernel("rotate_instances", size=lambda a: NOTHING)
def _rotate_instances(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    def change(d: fields.Domain, mats: Any) -> Any:
        euler = np.asarray(fields.values(a.rotation, d, "vector"), dtype=np.float64)
        pivot = np.asarray(fields.values(a.pivot, d, "vector"), dtype=np.float64)
        return ops.rotated_instances(mats, euler, pivot, a.local_space)

    return ops.change_instances(a.instances, a.selection, change, None)


@kernel("scale_instances", size=lambda a: NOTHING)
def _scale_instances(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    def change(d: fields.Domain, mats: Any) -> Any:
        factors = fields.values(a.scale, d, "vector")
        return ops.about(fields.values(a.center, d, "vector"), factors[:, :, None] * np.eye(3)[None])

    return ops.change_instances(a.instances, a.selection, change, a.local_space)


@kernel("delete", size=lambda a: NOTHING)
def _delete(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return ops.delete(a.geometry, a.selection, str(o["domain"]))


# ── mesh operations (issue 16) ────────────────────────────────────────────────────────────────


@kernel("merge_by_distance", size=lambda a: Size(*counts(a.geometry)[:1]))  # new positions; fewer faces
def _merge_by_distance(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return mesh_ops.merge_by_distance(a.geometry, a.distance)


def _subdivide_size(geo: GeometrySet, level: int) -> Size:
    s = shallow(geo)
    loose = len(geo.mesh.edges) if geo.mesh is not None else 0
    return Size(*mesh_ops.subdivided_size(s.faces, s.corners, s.vertices, loose, level))


@kernel("subdivide_mesh", size=lambda a: _subdivide_size(a.mesh, a.level))
def _subdivide_mesh(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return mesh_ops.subdivide(a.mesh, a.level)


def _hull_size(geo: GeometrySet) -> Size:
    n = counts(geo)[0]
    return Size(n, 2 * n, 6 * n)  # a hull of n points has at most 2n - 4 triangles


@kernel("convex_hull", size=lambda a: _hull_size(a.geometry))
def _convex_hull(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return mesh_ops.convex_hull(a.geometry)


@kernel("mesh_to_curve", size=lambda a: Size(2 * shallow(a.mesh).corners + 2 * shallow(a.mesh).vertices))
def _mesh_to_curve(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return mesh_ops.mesh_to_curve(a.mesh)


# ── curves of issue 16 ────────────────────────────────────────────────────────────────────────


@kernel("spiral", size=lambda a: Size(prim.spiral_points(a.resolution, a.rotations) + 1 if a.rotations > 0 else 0))
def _spiral(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return prim.spiral(a.resolution, a.rotations, a.start_radius, a.end_radius, a.height, a.reverse)


@kernel("star", size=lambda a: Size(2 * a.points))
def _star(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return prim.star(a.points, a.inner_radius, a.outer_radius, a.twist)


@kernel("quadratic_bezier", size=lambda a: Size(a.resolution + 1))
def _quadratic_bezier(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return prim.quadratic_bezier(a.resolution, a.start, a.middle, a.end)


@kernel("resample_curve", size=lambda a: Size(len(curve_points(a.curve)) * max(a.count, 1)))
def _resample_curve(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return sampling.resample(a.curve, a.count)


@kernel("curve_to_points", size=lambda a: Size(len(curve_points(a.curve)) * max(a.count, 1)))
def _curve_to_points(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return sampling.to_points(a.curve, a.count)


@kernel("trim_curve", size=lambda a: Size(sum(n + 2 for n in curve_points(a.curve))))
def _trim_curve(a: Any, o: Mapping[str, Any]) -> GeometrySet:
    return sampling.trim(a.curve, a.start, a.end)
