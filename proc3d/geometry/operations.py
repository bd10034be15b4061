"""Geometry operations with Blender's semantics: transform, join, instancing, curves to meshes."""

from __future__ import annotations

import math

import numpy as np

from proc3d.geometry.data import F64, Curves, GeometrySet, Instances, Mesh, Spline, join_meshes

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
        curves = Curves(tuple(Spline(_apply(s.points, m), s.cyclic) for s in geo.curves.splines), geo.curves.part)
    inst = tuple(Instances(i.geometry, np.einsum("ij,kjl->kil", m, i.transforms)) for i in geo.instances)
    return GeometrySet(mesh, curves, inst)


def transform(geo: GeometrySet, t: Vec, r: Vec, s: Vec) -> GeometrySet:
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


def instance(points: GeometrySet, geo: GeometrySet, rotation: Vec, scale: Vec) -> GeometrySet:
    # Blender instances on mesh vertices and curve points alike; instances carried by `points`
    # themselves are not instanced on (they are dropped, as Instance on Points does).
    pos = _points_of(points)
    if geo.is_empty or not len(pos):
        return GeometrySet()
    base = trs_matrix((0.0, 0.0, 0.0), rotation, scale)
    mats = np.repeat(base[None], len(pos), axis=0)
    mats[:, :3, 3] = pos
    return GeometrySet(instances=(Instances(geo, mats),))


def realize(geo: GeometrySet) -> GeometrySet:
    """Real geometry first, then each instance in order (as Realize Instances orders them)."""
    if not geo.instances:
        return geo
    pieces = [GeometrySet(geo.mesh, geo.curves)]
    for inst in geo.instances:
        inner = realize(inst.geometry)
        pieces += [transform_matrix(inner, m) for m in inst.transforms]
    return join(pieces)


def flip_faces(geo: GeometrySet) -> GeometrySet:
    """Reverse each face's winding, keeping its first corner ([a, b, c, d] → [a, d, c, b])."""
    m = geo.mesh
    if m is None or not len(m.face_sizes):
        return geo
    starts = np.concatenate([[0], np.cumsum(m.face_sizes)[:-1]])
    corners = m.corners.copy()
    for s, n in zip(starts, m.face_sizes, strict=True):
        corners[s + 1 : s + n] = m.corners[s + 1 : s + n][::-1]
    flipped = Mesh(m.vertices, m.face_sizes, corners, m.edges, m.face_part, m.parts)
    return GeometrySet(flipped, geo.curves, geo.instances)


def fill(geo: GeometrySet, mode: str) -> GeometrySet:
    """One n-gon per cyclic spline (mode "ngons"); Blender's n-gon starts at the second point.

    Triangle mode uses fan triangulation, which covers the same area as Blender's constrained
    Delaunay triangulation for convex outlines but not with the same triangles."""
    if geo.curves is None:
        return GeometrySet()
    verts, faces = [], []
    offset = 0
    for s in geo.curves.splines:
        n = len(s.points)
        if n < 3:
            continue
        verts.append(s.points)
        ring = [offset + (i + 1) % n for i in range(n)]
        if mode == "ngons":
            faces.append(ring)
        else:
            faces += [[ring[0], ring[i], ring[i + 1]] for i in range(1, n - 1)]
        offset += n
    if not verts:
        return GeometrySet()
    v = np.concatenate(verts)
    sizes = np.array([len(f) for f in faces], dtype=np.int64)
    return GeometrySet(
        mesh=Mesh(v, sizes, np.concatenate(faces).astype(np.int64), face_part=np.full(len(faces), -1, np.int64))
    )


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
    n = len(s.points)
    idx = np.arange(n)
    edges = np.stack([idx[:-1], idx[1:]], axis=1)
    if s.cyclic and n > 2:
        edges = np.concatenate([edges, [[n - 1, 0]]])
    return Mesh(s.points, edges=edges.astype(np.int64))


def _frames(s: Spline) -> tuple[F64, F64]:
    """Tangents and normals of a poly spline, minimum-twist style, seeded from cross(T, Z)."""
    p = s.points
    n = len(p)
    if s.cyclic:
        d = np.roll(p, -1, axis=0) - np.roll(p, 1, axis=0)
    else:
        d = np.empty_like(p)
        d[1:-1] = p[2:] - p[:-2]
        d[0] = p[1] - p[0]
        d[-1] = p[-1] - p[-2]
    tangents = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-30)
    normals = np.empty_like(p)
    first = np.cross(tangents[0], [0.0, 0.0, 1.0])
    if np.linalg.norm(first) < 1e-12:
        first = np.cross(tangents[0], [0.0, 1.0, 0.0])  # a tangent along Z
        first = np.array([1.0, 0.0, 0.0]) if np.linalg.norm(first) < 1e-12 else -first
    normals[0] = first / np.linalg.norm(first)
    for i in range(1, n):  # parallel transport: rotate the last normal by the change in tangent
        a, b = tangents[i - 1], tangents[i]
        axis = np.cross(a, b)
        sin = np.linalg.norm(axis)
        cos = float(np.dot(a, b))
        v = normals[i - 1]
        if sin > 1e-12:
            k = axis / sin
            v = v * cos + np.cross(k, v) * sin + k * np.dot(k, v) * (1 - cos)
        normals[i] = v / np.linalg.norm(v)
    return tangents, normals


def _sweep(path: Spline, profile: Spline, caps: bool) -> Mesh:
    tangents, normals = _frames(path)
    binormals = np.cross(tangents, normals)
    px, py = profile.points[:, 0], profile.points[:, 1]
    verts = (
        path.points[:, None, :]
        + px[None, :, None] * normals[:, None, :]
        + py[None, :, None] * binormals[:, None, :]
        + profile.points[None, :, 2:3] * tangents[:, None, :]
    ).reshape(-1, 3)
    n_path, n_prof = len(path.points), len(profile.points)
    faces = []
    rows = n_path if path.cyclic else n_path - 1
    cols = n_prof if profile.cyclic else n_prof - 1
    for i in range(rows):
        i2 = (i + 1) % n_path
        for j in range(cols):
            j2 = (j + 1) % n_prof
            faces.append([i * n_prof + j, i * n_prof + j2, i2 * n_prof + j2, i2 * n_prof + j])
    if caps and profile.cyclic and not path.cyclic and n_prof > 2:
        faces.append(list(range(n_prof - 1, -1, -1)))
        last = (n_path - 1) * n_prof
        faces.append([last + j for j in range(n_prof)])
    sizes = np.array([len(f) for f in faces], dtype=np.int64)
    corners = np.concatenate(faces).astype(np.int64) if faces else np.zeros(0, np.int64)
    return Mesh(verts, sizes, corners, face_part=np.full(len(faces), -1, np.int64))


def fillet(geo: GeometrySet, radius: float, count: int, limit_radius: bool) -> GeometrySet:
    """Poly fillet: each inner corner becomes `count + 1` points on an arc of `radius`."""
    if geo.curves is None:
        return geo
    splines = tuple(_fillet_spline(s, radius, count, limit_radius) for s in geo.curves.splines)
    return GeometrySet(geo.mesh, Curves(splines, geo.curves.part), geo.instances)


def _fillet_spline(s: Spline, radius: float, count: int, limit: bool) -> Spline:
    p = s.points
    n = len(p)
    if n < 3:
        return s
    out: list[F64] = []
    for i in range(n):
        if not s.cyclic and i in (0, n - 1):
            out.append(p[i : i + 1])
            continue
        prev, cur, nxt = p[(i - 1) % n], p[i], p[(i + 1) % n]
        a, b = prev - cur, nxt - cur
        la, lb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
        if la < 1e-12 or lb < 1e-12:
            out.append(np.repeat(cur[None], count + 1, axis=0))
            continue
        a, b = a / la, b / lb
        turn = math.pi - math.acos(max(-1.0, min(1.0, float(np.dot(a, b)))))
        r = radius
        d = r * math.tan(turn / 2)
        if limit and d > 0:
            # Keep each tangent point within half of its segment (Blender's Limit Radius).
            d_max = min(la, lb) / 2
            if d > d_max:
                r *= d_max / d
                d = d_max
        if turn < 1e-9 or r <= 0:
            out.append(np.repeat(cur[None], count + 1, axis=0))
            continue
        start = cur + a * d
        bisector = a + b
        center = cur + bisector / np.linalg.norm(bisector) * math.hypot(r, d)
        axis = np.cross(a, b)
        axis = -axis / np.linalg.norm(axis)
        v0 = start - center
        pts = []
        for j in range(count + 1):
            ang = turn * j / count
            c, sn = math.cos(ang), math.sin(ang)
            pts.append(center + v0 * c + np.cross(axis, v0) * sn + axis * np.dot(axis, v0) * (1 - c))
        out.append(np.array(pts))
    return Spline(np.concatenate(out), s.cyclic)


def vertex_normals(m: Mesh) -> F64:
    """Angle-weighted vertex normals (Blender's), from Newell face normals."""
    normals = np.zeros_like(m.vertices)
    start = 0
    for size in m.face_sizes:
        f = m.corners[start : start + size]
        start += size
        pts = m.vertices[f]
        nxt = np.roll(pts, -1, axis=0)
        fn = np.array(
            [
                np.sum((pts[:, 1] - nxt[:, 1]) * (pts[:, 2] + nxt[:, 2])),
                np.sum((pts[:, 2] - nxt[:, 2]) * (pts[:, 0] + nxt[:, 0])),
                np.sum((pts[:, 0] - nxt[:, 0]) * (pts[:, 1] + nxt[:, 1])),
            ]
        )
        length = np.linalg.norm(fn)
        if length < 1e-30:
            continue
        fn /= length
        for k in range(size):
            e1 = pts[(k + 1) % size] - pts[k]
            e2 = pts[k - 1] - pts[k]
            denom = np.linalg.norm(e1) * np.linalg.norm(e2)
            angle = math.acos(max(-1.0, min(1.0, float(np.dot(e1, e2) / denom)))) if denom > 0 else 0.0
            normals[f[k]] += fn * angle
    lengths = np.linalg.norm(normals, axis=1, keepdims=True)
    return np.where(lengths > 0, normals / np.maximum(lengths, 1e-30), 0.0)


def extrude(geo: GeometrySet, height: float, individual: bool) -> GeometrySet:
    """Extrude every face as one region along the vertex normals (Blender's Extrude Mesh, Faces).

    The result has Blender's vertices, faces and windings, but new vertices are numbered in the
    order of the vertices they copy and side faces in face-corner order, where Blender numbers
    them in its internal edge order: tests/test_conformance.py compares such results as sets."""
    m = geo.mesh
    if m is None or not len(m.face_sizes):
        return geo
    if individual:
        return join([extrude(GeometrySet(_single_face(m, i)), height, False) for i in range(len(m.face_sizes))])
    offsets = vertex_normals(m) * height
    edge_count: dict[tuple[int, int], int] = {}
    for f in m.faces:
        for u, v in zip(f, np.roll(f, -1), strict=True):
            key = (min(u, v), max(u, v))
            edge_count[key] = edge_count.get(key, 0) + 1
    # Boundary vertices are copied (the originals stay as the bottom rim); interior ones just move.
    boundary = np.unique([i for e, c in edge_count.items() if c == 1 for i in e]).astype(np.int64)
    interior = np.setdiff1d(np.unique(m.corners), boundary)
    new_index = np.arange(len(m.vertices), dtype=np.int64)
    new_index[boundary] = len(m.vertices) + np.arange(len(boundary))
    moved = m.vertices.copy()
    moved[interior] += offsets[interior]
    verts = np.concatenate([moved, m.vertices[boundary] + offsets[boundary]])
    faces = [new_index[f] for f in m.faces]
    sides = []
    for f in m.faces:
        for u, v in zip(f, np.roll(f, -1), strict=True):
            if edge_count[(min(u, v), max(u, v))] == 1:
                sides.append(np.array([new_index[v], new_index[u], u, v], dtype=np.int64))
    all_faces = faces + sides
    parts = np.concatenate([m.face_part, np.full(len(sides), -1, np.int64)])
    sizes = np.array([len(f) for f in all_faces], dtype=np.int64)
    mesh = Mesh(verts, sizes, np.concatenate(all_faces), m.edges, parts, m.parts)
    return GeometrySet(mesh, geo.curves, geo.instances)


def _single_face(m: Mesh, i: int) -> Mesh:
    f = m.faces[i]
    return Mesh(m.vertices[f], np.array([len(f)]), np.arange(len(f)), face_part=m.face_part[i : i + 1], parts=m.parts)


def boolean(a: GeometrySet, b: GeometrySet, operation: str) -> GeometrySet:
    """Mesh boolean through manifold3d (imported here only).

    The result has the volume and surface of Blender's exact solver, but manifold3d triangulates
    and numbers it its own way: compared by volume and bounds in the conformance tests. Inputs that
    are not closed manifolds are refused by manifold3d and give an empty mesh."""
    try:
        import manifold3d
    except ImportError:
        from proc3d.geometry.kernels import NotEvaluableError

        raise NotEvaluableError("boolean (install the mesh extra: pip install 'proc3d[mesh]')") from None

    def to_manifold(g: GeometrySet) -> manifold3d.Manifold:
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
