"""Geometry operations with Blender's semantics: transform, join, instancing, curves to meshes."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from proc3d.geometry import fields
from proc3d.geometry.data import F64, I64, NO_EDGES, Curves, GeometrySet, Instances, Mesh, Spline, join_meshes
from proc3d.geometry.topology import IdentityCache, bounded_cache

Vec = tuple[float, float, float]


def euler_matrix(r: Vec) -> F64:
    """Blender's Euler XYZ: X first, then Y, then Z (R = Rz·Ry·Rx)."""
    cx, cy, cz = (math.cos(a) for a in r)
    sx, sy, sz = (math.sin(a) for a in r)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    out: F64 = rz @ ry @ rx
    return out


def trs_matrix(t: Vec, r: Vec, s: Vec) -> F64:
    m = np.eye(4)
    if r == (0.0, 0.0, 0.0):  # most transforms only move or scale: no trigonometry
        m[0, 0], m[1, 1], m[2, 2] = s
    else:
        m[:3, :3] = euler_matrix(r) * np.asarray(s, dtype=np.float64)[None, :]
    m[:3, 3] = t
    return m


def _apply(points: F64, m: F64) -> F64:
    out: F64 = points @ m[:3, :3].T + m[:3, 3]
    return out


def transform_matrix(geo: GeometrySet, m: F64) -> GeometrySet:
    mesh = geo.mesh.with_vertices(_apply(geo.mesh.vertices, m)) if geo.mesh is not None else None
    curves = None
    if geo.curves is not None:
        curves = Curves(tuple(s.moved(_apply(s.points, m)) for s in geo.curves.splines))
    inst = tuple(Instances(i.geometry, np.einsum("ij,kjl->kil", m, i.transforms)) for i in geo.instances)
    return GeometrySet(mesh, curves, inst)


def transform(geo: GeometrySet, t: Vec, r: Vec, s: Vec) -> GeometrySet:
    if r == (0.0, 0.0, 0.0) and s == (1.0, 1.0, 1.0) and not geo.instances and geo.curves is None:
        if geo.mesh is None:
            return geo
        return GeometrySet(mesh=geo.mesh.with_vertices(geo.mesh.vertices + np.asarray(t)))  # a move: no matrix
    return transform_matrix(geo, trs_matrix(t, r, s))


def join(geos: list[GeometrySet]) -> GeometrySet:
    mesh = join_meshes([g.mesh for g in geos if g.mesh is not None])
    splines = tuple(s for g in geos if g.curves is not None for s in g.curves.splines)
    curves = Curves(splines) if splines else None
    inst = tuple(i for g in geos for i in g.instances)
    return GeometrySet(mesh, curves, inst)


def _points_of(geo: GeometrySet) -> F64:
    parts = []
    if geo.mesh is not None:
        parts.append(geo.mesh.vertices)
    if geo.curves is not None:
        parts += [s.points for s in geo.curves.splines]
    return np.concatenate(parts) if parts else np.zeros((0, 3))


def instance(points: GeometrySet, geo: GeometrySet, rotation: Any, scale: Any, selection: Any = True) -> GeometrySet:
    """Instance on Points. Rotation (radians), scale and selection are one value or fields; a field
    is evaluated on each component's points on their own (mesh vertices, then curve points), as
    Blender does, so `index` restarts at each component."""
    # Blender instances on mesh vertices and curve points alike; instances carried by `points`
    # themselves are not instanced on (they are dropped, as Instance on Points does).
    if geo.is_empty:
        return GeometrySet()
    if not any(isinstance(v, fields.Field) for v in (rotation, scale, selection)):
        pos = _points_of(points)
        if not len(pos) or not selection:
            return GeometrySet()
        base = trs_matrix((0.0, 0.0, 0.0), rotation, scale)
        mats = np.repeat(base[None], len(pos), axis=0)
        mats[:, :3, 3] = pos
        return GeometrySet(instances=(Instances(geo, mats),))
    blocks = []
    for domain in _point_domains(points):
        keep = fields.values(selection, domain, "bool")
        r = fields.values(rotation, domain, "vector")[keep]
        sc = fields.values(scale, domain, "vector")[keep]
        mats = np.zeros((int(keep.sum()), 4, 4))
        mats[:, :3, :3] = euler_matrices(r) * sc[:, None, :]
        mats[:, :3, 3] = domain.position[keep]
        mats[:, 3, 3] = 1.0
        blocks.append(mats)
    mats = np.concatenate(blocks) if blocks else np.zeros((0, 4, 4))
    return GeometrySet(instances=(Instances(geo, mats),)) if len(mats) else GeometrySet()


def set_position(geo: GeometrySet, selection: Any, position: Any, offset: Any) -> GeometrySet:
    """Set Position on each component's own points (mesh vertices, curve points, instance origins)."""

    def moved(domain: fields.Domain) -> F64:
        keep = fields.values(selection, domain, "bool")
        new = fields.values(position, domain, "vector") + fields.values(offset, domain, "vector")
        out: F64 = np.where(keep[:, None], new, domain.position)
        return out

    mesh, curves, inst = geo.mesh, geo.curves, geo.instances
    if mesh is not None and len(mesh.vertices):
        mesh = mesh.with_vertices(moved(mesh_points(mesh)))
    if curves is not None and curves.splines:
        flat = moved(curve_point_domain(curves))
        cuts = np.cumsum([len(s.points) for s in curves.splines])[:-1]
        splines = zip(curves.splines, np.split(flat, cuts), strict=True)
        curves = Curves(tuple(s.moved(p) for s, p in splines))
    if inst:
        mats = _instance_transforms(inst)
        mats[:, :3, 3] = moved(fields.points(mats[:, :3, 3], "instances"))
        inst = _with_transforms(inst, mats)
    return GeometrySet(mesh, curves, inst)


def set_curve_radius(geo: GeometrySet, selection: Any, radius: Any) -> GeometrySet:
    """Set Curve Radius: each selected curve point's radius. The others keep theirs, or get 0 on a
    spline that had none (Blender makes the attribute at 0, measured in 4.2 and 5.0)."""
    curves = geo.curves
    if curves is None or not curves.splines:
        return geo
    domain = curve_point_domain(curves)
    keep = fields.values(selection, domain, "bool")
    new = np.broadcast_to(np.asarray(fields.values(radius, domain, "float"), dtype=np.float64), keep.shape)
    old = np.concatenate([np.zeros(len(s.points)) if s.radius is None else s.radius for s in curves.splines])
    flat = np.where(keep, new, old)
    cuts = np.cumsum([len(s.points) for s in curves.splines])[:-1]
    splines = zip(curves.splines, np.split(flat, cuts), strict=True)
    return GeometrySet(
        geo.mesh, Curves(tuple(Spline(s.points, s.cyclic, s.part, r) for s, r in splines)), geo.instances
    )


def change_instances(geo: GeometrySet, selection: Any, change: Any, local: bool | None) -> GeometrySet:
    """Translate or Scale Instances: `change(domain, mats)` gives each instance's 4×4 change X,
    applied in its own frame (M·X) when `local`, else in the world's (X·M), as Blender does.
    Rotate Instances passes `local=None`: its change is the whole new transform."""
    if not geo.instances:
        return geo
    mats = _instance_transforms(geo.instances)
    domain = fields.points(mats[:, :3, 3].copy(), "instances")
    keep = fields.values(selection, domain, "bool")
    x = change(domain, mats)
    moved = x if local is None else np.matmul(mats, x) if local else np.matmul(x, mats)
    return GeometrySet(
        geo.mesh, geo.curves, _with_transforms(geo.instances, np.where(keep[:, None, None], moved, mats))
    )


def rotated_instances(mats: F64, euler: F64, pivot: F64, local: bool) -> F64:
    """Rotate Instances (node_geo_instances_rotate.cc): in local space, turns about the instance's
    own (normalized) axes, X then Y then Z, about the pivot carried into the world by the instance;
    else by the Euler rotation about the pivot. Either way the turn is applied on the world side,
    so a non-uniform scale of the instance stays along its own axes."""
    if local:
        axes = mats[:, :3, :3] / np.maximum(np.linalg.norm(mats[:, :3, :3], axis=1, keepdims=True), 1e-30)
        turn = _axis_angles(axes[:, :, 2], euler[:, 2]) @ _axis_angles(axes[:, :, 1], euler[:, 1])
        turn = turn @ _axis_angles(axes[:, :, 0], euler[:, 0])
        pivot = np.einsum("kij,kj->ki", mats[:, :3, :3], pivot) + mats[:, :3, 3]
    else:
        turn = euler_matrices(euler)
    out: F64 = np.matmul(about(pivot, turn), mats)
    return out


def _axis_angles(axis: F64, angle: F64) -> F64:
    """Rodrigues' rotation matrix for each (unit axis, angle) row."""
    x, y, z = axis[:, 0], axis[:, 1], axis[:, 2]
    c, s = np.cos(angle), np.sin(angle)
    t = 1.0 - c
    out = np.empty((len(axis), 3, 3))
    out[:, 0, 0], out[:, 0, 1], out[:, 0, 2] = c + x * x * t, x * y * t - z * s, x * z * t + y * s
    out[:, 1, 0], out[:, 1, 1], out[:, 1, 2] = x * y * t + z * s, c + y * y * t, y * z * t - x * s
    out[:, 2, 0], out[:, 2, 1], out[:, 2, 2] = x * z * t - y * s, y * z * t + x * s, c + z * z * t
    return out


def _instance_transforms(inst: tuple[Instances, ...]) -> F64:
    return np.concatenate([i.transforms for i in inst]).copy()


def _with_transforms(inst: tuple[Instances, ...], mats: F64) -> tuple[Instances, ...]:
    cuts = np.cumsum([len(i.transforms) for i in inst])[:-1]
    return tuple(Instances(i.geometry, m) for i, m in zip(inst, np.split(mats, cuts), strict=True))


def translations(v: F64) -> F64:
    out = np.repeat(np.eye(4)[None], len(v), axis=0)
    out[:, :3, 3] = v
    return out


def about(center: F64, linear: F64) -> F64:
    """T(c) · L · T(-c) for each row: a rotation or scale about a point."""
    out = np.repeat(np.eye(4)[None], len(center), axis=0)
    out[:, :3, :3] = linear
    out[:, :3, 3] = center - np.einsum("kij,kj->ki", linear, center)
    return out


def _point_domains(geo: GeometrySet) -> list[fields.Domain]:
    """The point domains of each component a point node works on: mesh vertices, curve points."""
    out = []
    if geo.mesh is not None and len(geo.mesh.vertices):
        out.append(mesh_points(geo.mesh))
    if geo.curves is not None and geo.curves.splines:
        out.append(curve_point_domain(geo.curves))
    return out


def curve_point_domain(curves: Curves) -> fields.Domain:
    """The control points of every spline, in order: a curve component's point domain."""
    return fields.points(np.concatenate([s.points for s in curves.splines]), "curve points")


def mesh_points(mesh: Mesh) -> fields.Domain:
    return fields.Domain(
        len(mesh.vertices), mesh.vertices, lambda: vertex_normals(mesh), "mesh vertices", mesh.point_rotation
    )


def euler_of_axes(x: F64, z: F64) -> F64:
    """The Euler XYZ rotations (K×3 radians) of the frames with X axis `x` and Z axis `z` (K×3; Y is
    z × x), as Blender's from_orthonormal_axes then to_euler: of mat3_normalized_to_eul's two
    solutions, the one with the smaller sum of magnitudes."""
    y = _cross(z, x)
    m = np.stack([x, y, z], axis=2)  # m[k, row, column]
    cy = np.hypot(m[:, 0, 0], m[:, 1, 0])
    e1 = np.stack(
        [np.arctan2(m[:, 2, 1], m[:, 2, 2]), np.arctan2(-m[:, 2, 0], cy), np.arctan2(m[:, 1, 0], m[:, 0, 0])], 1
    )
    e2 = np.stack(
        [np.arctan2(-m[:, 2, 1], -m[:, 2, 2]), np.arctan2(-m[:, 2, 0], -cy), np.arctan2(-m[:, 1, 0], -m[:, 0, 0])], 1
    )
    gimbal = cy <= 16.0 * 1.1920929e-07
    flat = np.stack([np.arctan2(-m[:, 1, 2], m[:, 1, 1]), np.arctan2(-m[:, 2, 0], cy), np.zeros(len(m))], 1)
    e1, e2 = np.where(gimbal[:, None], flat, e1), np.where(gimbal[:, None], flat, e2)
    smaller = np.abs(e1).sum(axis=1) > np.abs(e2).sum(axis=1)
    out: F64 = np.where(smaller[:, None], e2, e1)
    return out


def euler_matrices(r: F64) -> F64:
    """`euler_matrix` of each row of `r` (K×3 radians): K×3×3."""
    c, s = np.cos(r), np.sin(r)
    cx, cy, cz, sx, sy, sz = c[:, 0], c[:, 1], c[:, 2], s[:, 0], s[:, 1], s[:, 2]
    out = np.empty((len(r), 3, 3))
    out[:, 0, 0], out[:, 0, 1], out[:, 0, 2] = cy * cz, sx * sy * cz - cx * sz, cx * sy * cz + sx * sz
    out[:, 1, 0], out[:, 1, 1], out[:, 1, 2] = cy * sz, sx * sy * sz + cx * cz, cx * sy * sz - sx * cz
    out[:, 2, 0], out[:, 2, 1], out[:, 2, 2] = -sy, sx * cy, cx * cy
    return out


def realize(geo: GeometrySet) -> GeometrySet:
    """Real geometry first, then each instance in order (as Realize Instances orders them)."""
    if not geo.instances:
        return geo
    pieces = [GeometrySet(geo.mesh, geo.curves)]
    for inst in geo.instances:
        inner = realize(inst.geometry)
        if inner.curves is None and inner.mesh is not None:
            pieces.append(GeometrySet(mesh=_tile(inner.mesh, inst.transforms)))
        else:
            pieces += [transform_matrix(inner, m) for m in inst.transforms]
    return join(pieces)


_TILES = IdentityCache(4096)


def _tile(mesh: Mesh, mats: F64) -> Mesh:
    """K transformed copies of one mesh in one array operation; the copies' faces are cached."""
    k, n = len(mats), len(mesh.vertices)
    verts = np.matmul(mesh.vertices, mats[:, :3, :3].transpose(0, 2, 1)) + mats[:, None, :3, 3]

    def topology() -> tuple[I64, I64, I64, I64]:
        shift = (np.arange(k, dtype=np.int64) * n)[:, None]
        return (
            np.tile(mesh.face_sizes, k),
            (mesh.corners[None, :] + shift).ravel(),
            (mesh.edges[None, :, :] + shift[:, :, None]).reshape(-1, 2),
            np.tile(mesh.face_part, k),
        )

    sizes, corners, edges, parts = _TILES.get(
        (mesh.face_sizes, mesh.corners, mesh.edges, mesh.face_part), (k, n), topology
    )
    rotation = None if mesh.point_rotation is None else np.tile(mesh.point_rotation, (k, 1))
    return Mesh(verts.reshape(-1, 3), sizes, corners, edges, parts, mesh.parts, rotation)


def flip_faces(geo: GeometrySet) -> GeometrySet:
    """Reverse each face's winding, keeping its first corner ([a, b, c, d] → [a, d, c, b])."""
    m = geo.mesh
    if m is None or not len(m.face_sizes):
        return geo
    corners = _FLIPS.get((m.face_sizes, m.corners), None, lambda: _flipped_corners(m.face_sizes, m.corners))
    flipped = Mesh(m.vertices, m.face_sizes, corners, m.edges, m.face_part, m.parts)
    return GeometrySet(flipped, geo.curves, geo.instances)


_FLIPS = IdentityCache(1024)


def _flipped_corners(sizes: I64, corners: I64) -> I64:
    starts = np.repeat(np.cumsum(sizes) - sizes, sizes)
    local = np.arange(len(corners)) - starts
    n = np.repeat(sizes, sizes)
    out: I64 = corners[starts + np.where(local == 0, 0, n - local)]
    return out


def fill(geo: GeometrySet, mode: str) -> GeometrySet:
    """One n-gon per cyclic spline (mode "ngons"); Blender's n-gon starts at the second point.

    Triangle mode fans from that point, which covers the same area as Blender's constrained
    Delaunay triangulation for convex outlines but not with the same triangles. Either way the faces
    look up (+Z), as Blender's do, whichever way the outline runs: a clockwise one (a mirrored
    rectangle, an arc with a negative sweep) is filled in reverse."""
    if geo.curves is None:
        return GeometrySet()
    splines = [s for s in geo.curves.splines if len(s.points) >= 3]
    areas = [_twice_area(s.points) for s in splines]
    empty = [_no_area(s.points, a) for s, a in zip(splines, areas, strict=True)]
    flat = [(s, a < 0) for s, a, no in zip(splines, areas, empty, strict=True) if not no]
    wires = [_collapsed(s.points) for s, no in zip(splines, empty, strict=True) if no]
    if not flat and not wires:
        return GeometrySet()
    meshes = []
    if flat:
        sizes, corners, parts = _fill_topology(tuple((len(s.points), cw) for s, cw in flat), mode)
        meshes.append(Mesh(np.concatenate([s.points for s, _ in flat]), sizes, corners, face_part=parts))
    return GeometrySet(mesh=join_meshes([*meshes, *wires]))


def _twice_area(points: F64) -> float:
    """Twice the signed area the outline encloses in XY: negative when it runs clockwise."""
    # The shoelace formula with slices, not np.roll: fill runs on every live edit of an outline.
    x, y = points[:, 0], points[:, 1]
    return float(x[:-1] @ y[1:] - x[1:] @ y[:-1]) + float(x[-1] * y[0] - x[0] * y[-1])


def _no_area(points: F64, twice: float) -> bool:
    """An outline that encloses nothing in XY (a rectangle of height 0, a circle of radius 0)."""
    xy = points[:, :2]
    extent = float((xy.max(axis=0) - xy.min(axis=0)).max())
    return abs(twice) / 2 <= 1e-9 * max(extent * extent, 1e-30)


def _collapsed(points: F64) -> Mesh:
    """What Blender's fill (a constrained Delaunay triangulation) makes of an outline without area:
    its distinct points, in order of first appearance, joined by loose edges; no face."""
    keys = np.round(points, 9)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    loop = rank[inverse.ravel()]
    pairs = np.stack([loop, np.roll(loop, -1)], axis=1)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    edges = np.unique(np.sort(pairs, axis=1)[:, ::-1], axis=0) if len(pairs) else NO_EDGES
    return Mesh(points[first[order]], edges=edges.astype(np.int64))


@bounded_cache()
def _fill_topology(outlines: tuple[tuple[int, bool], ...], mode: str) -> tuple[I64, I64, I64]:
    """Faces for outlines of the given (length, clockwise), their points in order."""
    faces: list[list[int]] = []
    offset = 0
    for n, clockwise in outlines:
        ring = [offset + (i + 1) % n for i in range(n)]
        if clockwise:  # the same first corner, the other way round
            ring = ring[:1] + ring[:0:-1]
        if mode == "ngons":
            faces.append(ring)
        else:
            faces += [[ring[0], ring[i], ring[i + 1]] for i in range(1, n - 1)]
        offset += n
    sizes = np.array([len(f) for f in faces], dtype=np.int64)
    return sizes, np.concatenate(faces).astype(np.int64), np.full(len(faces), -1, np.int64)


def curve_to_mesh(curve: GeometrySet, profile: GeometrySet, fill_caps: bool) -> GeometrySet:
    if curve.curves is None:
        return GeometrySet()
    prof = profile.curves.splines if profile.curves is not None else ()
    meshes = []
    for spline in curve.curves.splines:
        if not prof:
            meshes.append(_wire(spline))
            continue
        for p in prof:
            meshes.append(_sweep(spline, p, fill_caps))
    mesh = join_meshes(meshes)
    return GeometrySet(mesh=mesh)


def _wire(s: Spline) -> Mesh:
    return Mesh(s.points, edges=_wire_edges(len(s.points), s.cyclic))


@bounded_cache()
def _wire_edges(n: int, cyclic: bool) -> I64:
    idx = np.arange(n)
    edges = np.stack([idx[:-1], idx[1:]], axis=1)
    if cyclic and n > 2:
        edges = np.concatenate([edges, [[n - 1, 0]]])
    out: I64 = edges.astype(np.int64)
    return out


def frames(s: Spline) -> tuple[F64, F64]:
    """Tangents and normals of a poly spline, minimum-twist style, seeded from cross(T, Z).

    The parallel transport is sequential, so it runs on plain floats (numpy per 3-vector costs more
    than the arithmetic). Cyclic curves get no end-to-end twist correction: exact for planar ones."""
    p = s.points
    if len(p) == 1:  # Blender's tangent of a lone point (a trim to one point, say) is +Z
        d = np.array([[0.0, 0.0, 1.0]])
    elif s.cyclic:
        d = np.roll(p, -1, axis=0) - np.roll(p, 1, axis=0)
    else:
        d = np.empty_like(p)
        d[1:-1] = p[2:] - p[:-2]
        d[0] = p[1] - p[0]
        d[-1] = p[-1] - p[-2]
    d = _bisect_uneven(p, s.cyclic, d)
    tangents = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-30)
    # Blender's first normal (calculate_normals_minimum): (t.y, -t.x, 0) normalised, or +X where the
    # tangent is within 1e-4 of ±Z (|t.x| + |t.y|), whichever way it points.
    tx, ty = float(tangents[0][0]), float(tangents[0][1])
    if abs(tx) + abs(ty) < 1e-4:
        first = np.array([1.0, 0.0, 0.0])
    else:
        first = _cross(tangents[0], np.array([0.0, 0.0, 1.0]))
        first = first / np.linalg.norm(first)
    t = tangents.tolist()
    vx, vy, vz = first.tolist()
    out = [(vx, vy, vz)]
    for i in range(1, len(t)):  # rotate the last normal by the change in tangent (Rodrigues)
        (ax, ay, az), (bx, by, bz) = t[i - 1], t[i]
        kx, ky, kz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
        sin = math.sqrt(kx * kx + ky * ky + kz * kz)
        if sin > 1e-12:
            cos = ax * bx + ay * by + az * bz
            kx, ky, kz = kx / sin, ky / sin, kz / sin
            dot = (kx * vx + ky * vy + kz * vz) * (1 - cos)
            cx, cy, cz = ky * vz - kz * vy, kz * vx - kx * vz, kx * vy - ky * vx
            vx, vy, vz = vx * cos + cx * sin + kx * dot, vy * cos + cy * sin + ky * dot, vz * cos + cz * sin + kz * dot
            n = math.sqrt(vx * vx + vy * vy + vz * vz)
            vx, vy, vz = vx / n, vy / n, vz / n
        out.append((vx, vy, vz))
    return tangents, np.array(out)


def _bisect_uneven(p: F64, cyclic: bool, d: F64) -> F64:
    """Blender's poly tangent bisects the unit directions of the two segments at a point. Where they
    are as long as each other that is the direction of the central difference `d`, kept as it is
    (to the bit: the snapshots of programs swept along even curves); elsewhere it is the bisector
    (a spiral widening, a trimmed or a star-shaped path)."""
    if len(p) < 3:
        return d
    ahead = (np.roll(p, -1, axis=0) - p)[: len(p) if cyclic else len(p) - 1]
    size = np.linalg.norm(ahead, axis=1)
    before, after = (np.roll(size, 1), size) if cyclic else (size[:-1], size[1:])
    uneven = np.abs(before - after) > 1e-9 * np.maximum(before, after)
    if not uneven.any():
        return d
    unit = ahead / np.maximum(size, 1e-30)[:, None]
    bisect = unit + np.roll(unit, 1, axis=0) if cyclic else unit[1:] + unit[:-1]
    out = d.copy()
    inner = out if cyclic else out[1:-1]
    inner[uneven] = bisect[uneven]
    return out


def _sweep(path: Spline, profile: Spline, caps: bool) -> Mesh:
    tangents, normals = frames(path)
    binormals = _cross(tangents, normals)
    px, py, pz = profile.points[:, 0], profile.points[:, 1], profile.points[:, 2]
    if path.radius is not None:  # the profile at each path point scaled by its radius
        px, py, pz = (path.radius[:, None] * c[None, :] for c in (px, py, pz))
    else:
        px, py, pz = px[None, :], py[None, :], pz[None, :]
    verts = (
        path.points[:, None, :]
        + px[:, :, None] * normals[:, None, :]
        + py[:, :, None] * binormals[:, None, :]
        + pz[:, :, None] * tangents[:, None, :]
    ).reshape(-1, 3)
    sizes, corners, parts = _sweep_topology(len(path.points), path.cyclic, len(profile.points), profile.cyclic, caps)
    return Mesh(verts, sizes, corners, face_part=parts)


@bounded_cache()
def _sweep_topology(n_path: int, path_cyclic: bool, n_prof: int, prof_cyclic: bool, caps: bool) -> tuple[I64, I64, I64]:
    rows = n_path if path_cyclic else n_path - 1
    cols = n_prof if prof_cyclic else n_prof - 1
    i = np.arange(rows)[:, None]
    j = np.arange(cols)[None, :]
    i2, j2 = (i + 1) % n_path, (j + 1) % n_prof
    quads = np.stack([i * n_prof + j, i * n_prof + j2, i2 * n_prof + j2, i2 * n_prof + j], axis=-1).reshape(-1, 4)
    faces = [quads.ravel()]
    sizes = [np.full(len(quads), 4, dtype=np.int64)]
    if caps and prof_cyclic and not path_cyclic and n_prof > 2:
        last = (n_path - 1) * n_prof
        faces += [np.arange(n_prof - 1, -1, -1), last + np.arange(n_prof)]
        sizes.append(np.array([n_prof, n_prof], dtype=np.int64))
    size = np.concatenate(sizes)
    return size, np.concatenate(faces).astype(np.int64), np.full(len(size), -1, np.int64)


def fillet(geo: GeometrySet, radius: float, count: int, limit_radius: bool) -> GeometrySet:
    """Poly fillet: each inner corner becomes `count + 1` points on an arc of `radius`."""
    if geo.curves is None:
        return geo
    splines = tuple(_fillet_spline(s, radius, count, limit_radius) for s in geo.curves.splines)
    return GeometrySet(geo.mesh, Curves(splines), geo.instances)


def _fillet_spline(s: Spline, radius: float, count: int, limit: bool) -> Spline:
    """All corners at once: each becomes `count + 1` points from its tangent point on the incoming
    segment, around the arc's centre, to its tangent point on the outgoing one."""
    p = s.points
    n = len(p)
    if n < 3:
        return s
    a = np.roll(p, 1, axis=0) - p  # towards the previous point
    b = np.roll(p, -1, axis=0) - p  # towards the next point
    la, lb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    ok = (la > 1e-12) & (lb > 1e-12)
    a = a / np.where(ok, la, 1.0)[:, None]
    b = b / np.where(ok, lb, 1.0)[:, None]
    turn = np.pi - np.arccos(np.clip(np.einsum("ij,ij->i", a, b), -1.0, 1.0))
    d = radius * np.tan(turn / 2)
    r = np.full(n, float(radius))
    if limit:
        # Keep each tangent point within half of its segment (Blender's Limit Radius).
        d_max = np.minimum(la, lb) / 2
        over = d > d_max
        r = np.where(over & (d > 0), r * d_max / np.where(d > 0, d, 1.0), r)
        d = np.where(over, d_max, d)
    ok &= (turn > 1e-9) & (r != 0)  # a negative radius is Blender's too: the arc swings outside the corner
    if not s.cyclic:
        ok[[0, -1]] = False
    bis = a + b
    bis /= np.maximum(np.linalg.norm(bis, axis=1, keepdims=True), 1e-30)
    center = p + bis * np.hypot(r, d)[:, None]
    axis = _cross(b, a)
    axis /= np.maximum(np.linalg.norm(axis, axis=1, keepdims=True), 1e-30)
    v0 = p + a * d[:, None] - center
    ang = turn[:, None] * (np.arange(count + 1) / count)[None, :]  # n × (count+1)
    c, sn = np.cos(ang)[..., None], np.sin(ang)[..., None]
    kv = np.einsum("ij,ij->i", axis, v0)[:, None, None]
    arcs = center[:, None] + v0[:, None] * c + _cross(axis, v0)[:, None] * sn + axis[:, None] * kv * (1 - c)
    if (r < 0).any():
        # Blender places the arc's ends at the tangent points and rotates only the middle points; for
        # a positive radius the rotation lands on the end anyway, for a negative one it does not.
        arcs[:, -1] = p + b * d[:, None]
    arcs = np.where(ok[:, None, None], arcs, p[:, None, :])  # straight or degenerate corners repeat the point
    # An open spline's ends stay single points.
    pts = arcs.reshape(-1, 3) if s.cyclic else np.concatenate([p[:1], arcs[1:-1].reshape(-1, 3), p[-1:]])
    radii = None
    if s.radius is not None:  # an arc's points take its corner's radius (Blender copies point attributes)
        copies = np.full(n, count + 1) if s.cyclic else np.concatenate([[1], np.full(n - 2, count + 1), [1]])
        radii = np.repeat(s.radius, copies)
    return Spline(pts, s.cyclic, s.part, radii)


def _cross(a: F64, b: F64) -> F64:
    # np.cross spends more time checking and moving axes than computing, for N×3 arrays.
    out: F64 = np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )
    return out


_CORNER_RINGS = IdentityCache(1024)


def _corner_rings(sizes: I64, corners: I64) -> tuple[I64, I64, I64]:
    """For each corner: the next and previous corner's vertex in its face, and the face index."""
    starts = np.repeat(np.cumsum(sizes) - sizes, sizes)
    local = np.arange(len(corners)) - starts
    n = np.repeat(sizes, sizes)
    face = np.repeat(np.arange(len(sizes)), sizes)
    return corners[starts + (local + 1) % n], corners[starts + (local - 1) % n], face


def _newell_terms(m: Mesh) -> tuple[F64, I64]:
    """Each corner's term of its face's Newell normal, and the face of each corner."""
    nxt, _, face = _CORNER_RINGS.get((m.face_sizes, m.corners), None, lambda: _corner_rings(m.face_sizes, m.corners))
    p, pn = m.vertices[m.corners], m.vertices[nxt]
    terms: F64 = np.stack(
        [
            (p[:, 1] - pn[:, 1]) * (p[:, 2] + pn[:, 2]),
            (p[:, 2] - pn[:, 2]) * (p[:, 0] + pn[:, 0]),
            (p[:, 0] - pn[:, 0]) * (p[:, 1] + pn[:, 1]),
        ],
        axis=1,
    )
    return terms, face


def face_normals(m: Mesh) -> F64:
    """Unit Newell normal of each face."""
    if not len(m.face_sizes):
        return np.zeros((0, 3))
    terms, face = _newell_terms(m)
    fn = np.zeros((len(m.face_sizes), 3))
    np.add.at(fn, face, terms)
    out: F64 = fn / np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-30)
    return out


def delete(geo: GeometrySet, selection: Any, domain: str) -> GeometrySet:
    """Delete Geometry, mode All: the selected elements of `domain` go, with what only they used;
    what stays keeps its order (measured on Blender 4.2 and 5.0)."""
    mesh, curves, inst = geo.mesh, geo.curves, geo.instances
    if domain == "point":
        if mesh is not None and len(mesh.vertices):
            mesh = _delete_vertices(mesh, fields.values(selection, mesh_points(mesh), "bool"))
        if curves is not None and curves.splines:
            flat = curve_point_domain(curves)
            gone = fields.values(selection, flat, "bool")
            cuts = np.cumsum([len(s.points) for s in curves.splines])[:-1]
            kept = [s.kept(~g) for s, g in zip(curves.splines, np.split(gone, cuts), strict=True)]
            curves = Curves(tuple(s for s in kept if len(s.points)))
    elif domain == "face" and mesh is not None and len(mesh.face_sizes):
        m = mesh
        centres = np.add.reduceat(m.vertices[m.corners], np.cumsum(m.face_sizes) - m.face_sizes)
        where = fields.Domain(len(m.face_sizes), centres / m.face_sizes[:, None], lambda: face_normals(m), "faces")
        mesh = _delete_faces(mesh, fields.values(selection, where, "bool"))
    elif domain == "spline" and curves is not None and curves.splines:
        centres = np.array([s.points.mean(axis=0) for s in curves.splines])
        gone = fields.values(selection, fields.points(centres, "splines"), "bool")
        curves = Curves(tuple(s for s, g in zip(curves.splines, gone, strict=True) if not g))
    elif domain == "instance" and inst:
        mats = _instance_transforms(inst)
        gone = fields.values(selection, fields.points(mats[:, :3, 3].copy(), "instances"), "bool")
        cuts = np.cumsum([len(i.transforms) for i in inst])[:-1]
        pieces = zip(inst, np.split(gone, cuts), strict=True)
        inst = tuple(Instances(i.geometry, i.transforms[~g]) for i, g in pieces if (~g).any())
    return GeometrySet(
        mesh if mesh is None or len(mesh.vertices) else None, curves if curves is None or curves.splines else None, inst
    )


def _face_index(m: Mesh) -> I64:
    return np.repeat(np.arange(len(m.face_sizes)), m.face_sizes)


def _face_edges(m: Mesh, faces: I64) -> I64:
    """The distinct edges (sorted pairs) of the given faces, in the order their corners meet them."""
    if not len(faces):
        return np.zeros((0, 2), dtype=np.int64)
    nxt, _, face = _CORNER_RINGS.get((m.face_sizes, m.corners), None, lambda: _corner_rings(m.face_sizes, m.corners))
    keep = np.isin(face, faces)
    pairs = np.sort(np.stack([m.corners[keep], m.corners[nxt][keep]], axis=1), axis=1)
    _, first = np.unique(pairs, axis=0, return_index=True)
    out: I64 = pairs[np.sort(first)]
    return out


def _compacted(m: Mesh, keep_faces: np.ndarray[Any, Any], keep_verts: np.ndarray[Any, Any], edges: I64) -> Mesh:
    remap = np.cumsum(keep_verts) - 1
    corner_keep = np.repeat(keep_faces, m.face_sizes)
    edges = edges[keep_verts[edges].all(axis=1)] if len(edges) else edges
    return Mesh(
        m.vertices[keep_verts],
        m.face_sizes[keep_faces],
        remap[m.corners[corner_keep]],
        remap[edges].reshape(-1, 2),
        m.face_part[keep_faces],
        m.parts,
        None if m.point_rotation is None else m.point_rotation[keep_verts],
    )


def _delete_vertices(m: Mesh, gone: np.ndarray[Any, Any]) -> Mesh:
    # A face with a deleted vertex goes; its edges between kept vertices stay, as loose edges.
    face_gone = np.zeros(len(m.face_sizes), dtype=bool)
    np.logical_or.at(face_gone, _face_index(m), gone[m.corners])
    kept_face_edges = {tuple(e) for e in _face_edges(m, np.flatnonzero(~face_gone)).tolist()}
    orphans = [e for e in _face_edges(m, np.flatnonzero(face_gone)).tolist() if tuple(e) not in kept_face_edges]
    edges = np.concatenate([m.edges, np.array(orphans, dtype=np.int64).reshape(-1, 2)])
    return _compacted(m, ~face_gone, ~gone, edges)


def _delete_faces(m: Mesh, gone: np.ndarray[Any, Any]) -> Mesh:
    # The face goes with the edges and vertices no remaining face or loose edge uses.
    used_by_gone = np.zeros(len(m.vertices), dtype=bool)
    used_by_gone[m.corners[np.repeat(gone, m.face_sizes)]] = True
    still_used = np.zeros(len(m.vertices), dtype=bool)
    still_used[m.corners[np.repeat(~gone, m.face_sizes)]] = True
    still_used[m.edges.ravel()] = True
    return _compacted(m, ~gone, ~used_by_gone | still_used, m.edges)


def vertex_normals(m: Mesh) -> F64:
    """Angle-weighted vertex normals (Blender's), from Newell face normals; vectorised over corners."""
    if not len(m.face_sizes):
        return np.zeros_like(m.vertices)
    if len(m.face_sizes) == 1:  # one face (a filled outline): every vertex has its normal
        fn1 = _newell_terms(m)[0].sum(axis=0)
        fn1 /= max(float(np.linalg.norm(fn1)), 1e-30)
        out1: F64 = np.zeros_like(m.vertices)
        out1[m.corners] = fn1
        return out1
    nxt, prv, face = _CORNER_RINGS.get((m.face_sizes, m.corners), None, lambda: _corner_rings(m.face_sizes, m.corners))
    p, pn, pp = m.vertices[m.corners], m.vertices[nxt], m.vertices[prv]
    fn = face_normals(m)
    e1, e2 = pn - p, pp - p
    denom = np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
    cos = np.clip(np.einsum("ij,ij->i", e1, e2) / np.maximum(denom, 1e-30), -1.0, 1.0)
    angle = np.where(denom > 0, np.arccos(cos), 0.0)
    normals = np.zeros_like(m.vertices)
    np.add.at(normals, m.corners, fn[face] * angle[:, None])
    lengths = np.linalg.norm(normals, axis=1, keepdims=True)
    out: F64 = np.where(lengths > 0, normals / np.maximum(lengths, 1e-30), 0.0)
    return out


_EXTRUSIONS = IdentityCache(1024)


def extrude(geo: GeometrySet, height: float, individual: bool) -> GeometrySet:
    """Extrude every face as one region along its faces' normals (Blender's Extrude Mesh, Faces).

    The result has Blender's vertices, faces and windings, but new vertices are numbered in the
    order of the vertices they copy and side faces in face-corner order, where Blender numbers
    them in its internal edge order: tests/test_conformance.py compares such results as sets."""
    m = geo.mesh
    if m is None or not len(m.face_sizes):
        return geo
    if individual:
        return join([extrude(GeometrySet(_single_face(m, i)), height, False) for i in range(len(m.face_sizes))])
    offsets = _face_normal_means(m) * height
    boundary, interior, sizes, corners, parts = _EXTRUSIONS.get(
        (m.face_sizes, m.corners, m.face_part), len(m.vertices), lambda: _extrude_topology(m)
    )
    moved = m.vertices.copy()
    moved[interior] += offsets[interior]
    verts = np.concatenate([moved, m.vertices[boundary] + offsets[boundary]])
    mesh = Mesh(verts, sizes, corners, m.edges, parts, m.parts)
    return GeometrySet(mesh, geo.curves, geo.instances)


def _face_normal_means(m: Mesh) -> F64:
    """Per vertex, the mean of the unit normals of its faces, one per corner: Blender's region
    extrude evaluates its offset (the normal) on faces and mixes it onto the vertices so, neither
    weighting by angle nor normalising (a vertex on a bend moves less than the height)."""
    sums = np.zeros_like(m.vertices)
    np.add.at(sums, m.corners, face_normals(m)[_face_index(m)])
    counts = np.bincount(m.corners, minlength=len(m.vertices))[:, None]
    out: F64 = sums / np.maximum(counts, 1)
    return out


def _extrude_topology(m: Mesh) -> tuple[I64, I64, I64, I64, I64]:
    starts = np.repeat(np.cumsum(m.face_sizes) - m.face_sizes, m.face_sizes)
    local = np.arange(len(m.corners)) - starts
    nxt = m.corners[starts + (local + 1) % np.repeat(m.face_sizes, m.face_sizes)]
    edges = np.sort(np.stack([m.corners, nxt], axis=1), axis=1)
    _, inverse, counts = np.unique(edges, axis=0, return_inverse=True, return_counts=True)
    on_boundary = counts[inverse.ravel()] == 1  # per corner: its edge to the next corner is a boundary
    # Boundary vertices are copied (the originals stay as the bottom rim); interior ones just move.
    boundary = np.unique(edges[on_boundary])
    interior = np.setdiff1d(np.unique(m.corners), boundary)
    new_index = np.arange(len(m.vertices), dtype=np.int64)
    new_index[boundary] = len(m.vertices) + np.arange(len(boundary))
    u, v = m.corners[on_boundary], nxt[on_boundary]
    sides = np.stack([new_index[v], new_index[u], u, v], axis=1)
    corners = np.concatenate([new_index[m.corners], sides.ravel()])
    sizes = np.concatenate([m.face_sizes, np.full(len(sides), 4, dtype=np.int64)])
    parts = np.concatenate([m.face_part, np.full(len(sides), -1, np.int64)])
    return boundary.astype(np.int64), interior.astype(np.int64), sizes, corners.astype(np.int64), parts


def _single_face(m: Mesh, i: int) -> Mesh:
    f = m.faces[i]
    return Mesh(m.vertices[f], np.array([len(f)]), np.arange(len(f)), face_part=m.face_part[i : i + 1], parts=m.parts)


def boolean(a: GeometrySet, b: GeometrySet, operation: str) -> GeometrySet:
    """Mesh boolean through manifold3d (imported here only).

    The result has the volume and surface of Blender's exact solver, but manifold3d triangulates
    and numbers it its own way: compared by volume and bounds in the conformance tests. Inputs that
    are not closed manifolds are refused by manifold3d and give an empty mesh."""
    from proc3d.optional import require

    # Missing, it is PCG331, which the evaluator points at this node.
    manifold3d = require("manifold3d", "a boolean in the reference evaluator")

    def to_manifold(g: GeometrySet) -> Any:
        m = g.mesh
        if m is None or not len(m.face_sizes):
            return manifold3d.Manifold()
        from proc3d.geometry.data import triangulate

        mesh = manifold3d.Mesh(
            vert_properties=m.vertices.astype(np.float32), tri_verts=triangulate(m).astype(np.uint32)
        )
        mesh.merge()
        return manifold3d.Manifold(mesh)

    ma, mb = to_manifold(a), to_manifold(b)
    out = {"union": ma + mb, "difference": ma - mb, "intersect": ma ^ mb}[operation]
    res = out.to_mesh()
    verts = np.asarray(res.vert_properties, dtype=np.float64)[:, :3]
    tris = np.asarray(res.tri_verts, dtype=np.int64)
    mesh = Mesh(
        verts if len(tris) else np.zeros((0, 3)),
        np.full(len(tris), 3, dtype=np.int64),
        tris.ravel(),
        face_part=np.full(len(tris), -1, np.int64),
    )
    return GeometrySet(mesh=mesh)
