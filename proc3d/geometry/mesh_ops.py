"""Mesh operations with Blender's semantics: merge by distance, simple subdivision, convex hull,
mesh to curve.

Blender numbers the results of the first three through its internal edge order and KD-tree
(merge), OpenSubdiv (subdivision) and Bullet (hull): the evaluator gives the same vertices, faces
and windings, numbered its own way, and tests/test_conformance.py compares them as sets.
"""

from __future__ import annotations

import math

import numpy as np

from proc3d.geometry.data import F64, I64, NO_EDGES, Curves, GeometrySet, Instances, Mesh, Spline


def mesh_edges(m: Mesh) -> I64:
    """Every edge of the mesh once: the faces' edges sorted by their vertices, then its loose edges.
    (Blender stores an edge order of its own; only the chaining of mesh_to_curve depends on it.)"""
    if not len(m.face_sizes):
        return m.edges
    starts = np.repeat(np.cumsum(m.face_sizes) - m.face_sizes, m.face_sizes)
    local = np.arange(len(m.corners)) - starts
    nxt = m.corners[starts + (local + 1) % np.repeat(m.face_sizes, m.face_sizes)]
    pairs = np.sort(np.stack([m.corners, nxt], axis=1), axis=1)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    # Sorted: a cube's edges then chain as Blender's do (its own order; a grid's differs).
    out: I64 = np.concatenate([np.unique(pairs, axis=0), m.edges]).astype(np.int64)
    return out


# ── merge by distance ─────────────────────────────────────────────────────────────────────────


def _clusters(points: F64, distance: float) -> I64:
    """For each point, the first point of its cluster: in index order, a point not yet taken takes
    every point not yet taken within `distance` (Blender's KD-tree visits them in its own order,
    which only matters for chains of points each within the distance of the next)."""
    n = len(points)
    keys, first, inverse = np.unique(points, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    target = first[inverse]  # exact duplicates: the first of each
    if distance <= 0 or len(keys) < 2:
        return target if distance > 0 else np.arange(n, dtype=np.int64)
    order = np.argsort(first)  # distinct positions in order of first appearance
    pos = keys[order]
    cell = np.floor(pos / distance).astype(np.int64)
    grid: dict[tuple[int, int, int], list[int]] = {}
    for i, key in enumerate(map(tuple, cell.tolist())):
        grid.setdefault(key, []).append(i)
    owner = np.full(len(pos), -1, dtype=np.int64)
    d2 = distance * distance
    offsets = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)]
    for i, (cx, cy, cz) in enumerate(cell.tolist()):
        if owner[i] >= 0:
            continue
        owner[i] = i
        for a, b, c in offsets:
            for j in grid.get((cx + a, cy + b, cz + c), ()):
                if owner[j] < 0 and float(((pos[j] - pos[i]) ** 2).sum()) <= d2:
                    owner[j] = i
    rank = np.empty(len(pos), dtype=np.int64)
    rank[order] = np.arange(len(pos))
    out: I64 = first[order][owner[rank[inverse]]]
    return out


def merge_by_distance(geo: GeometrySet, distance: float) -> GeometrySet:
    """Blender's Merge by Distance, mode All, on the mesh (and inside instances): each cluster of
    vertices becomes its first vertex, at the cluster's mean position (Blender averages them,
    measured); faces lose the corners that merged into their neighbour, a face left with fewer
    than three corners goes (its edges stay, loose), and a face on the same vertices as an earlier
    one goes (two cubes joined face to face keep one of the shared faces, measured). Curves are
    left alone, as Blender leaves them."""
    inst = tuple(Instances(merge_by_distance(i.geometry, distance), i.transforms) for i in geo.instances)
    m = geo.mesh
    if m is None or not len(m.vertices):
        return GeometrySet(m, geo.curves, inst)
    target = _clusters(m.vertices, distance)
    keep = target == np.arange(len(target))
    if keep.all():
        return GeometrySet(m, geo.curves, inst)
    new_index = np.cumsum(keep) - 1
    remap = new_index[target]
    sums = np.zeros((int(keep.sum()), 3))
    np.add.at(sums, remap, m.vertices)
    counts = np.bincount(remap, minlength=len(sums)).astype(np.float64)
    vertices = sums / counts[:, None]
    vertices[counts == 1] = m.vertices[keep][counts == 1]  # bit for bit where nothing merged
    faces, parts, loose = [], [], [tuple(e) for e in remap[m.edges].tolist()]
    seen: set[tuple[int, ...]] = set()
    for face, part in zip(m.faces, m.face_part.tolist(), strict=True):
        ring = remap[face].tolist()
        ring = [v for k, v in enumerate(ring) if v != ring[k - 1]] if len(ring) > 1 else ring
        if len(set(ring)) < 3:
            loose += [(ring[k - 1], ring[k]) for k in range(len(ring))] if len(ring) == 2 else []
            continue
        key = tuple(sorted(ring))
        if key in seen:
            continue
        seen.add(key)
        faces.append(ring)
        parts.append(part)
    sizes = np.array([len(f) for f in faces], dtype=np.int64)
    corners = np.array([v for f in faces for v in f], dtype=np.int64)
    mesh = Mesh(vertices, sizes, corners, _loose(loose, faces), np.array(parts, dtype=np.int64), m.parts)
    return GeometrySet(mesh, geo.curves, inst)


def _loose(pairs: list[tuple[int, ...]], faces: list[list[int]]) -> I64:
    """The edges of `pairs` that are neither collapsed, repeated, nor an edge of a face."""
    in_faces = {tuple(sorted((f[k - 1], f[k]))) for f in faces for k in range(len(f))}
    out: list[tuple[int, ...]] = []
    seen: set[tuple[int, ...]] = set()
    for u, v in pairs:
        key = (min(u, v), max(u, v))
        if u != v and key not in seen and key not in in_faces:
            seen.add(key)
            out.append((u, v))
    return np.array(out, dtype=np.int64).reshape(-1, 2) if out else NO_EDGES


# ── subdivide mesh ────────────────────────────────────────────────────────────────────────────


def subdivide(geo: GeometrySet, level: int) -> GeometrySet:
    """Blender's Subdivide Mesh (OpenSubdiv's simple scheme): `level` times, every edge gets its
    midpoint and every face of n corners becomes n quads around its centre; loose edges are split
    too (measured). Vertices: the old ones, then the edges' midpoints, then the faces' centres."""
    m = geo.mesh
    if m is None or level <= 0:
        return geo
    for _ in range(level):
        m = _subdivide_once(m)
    return GeometrySet(m, geo.curves, geo.instances)


def _subdivide_once(m: Mesh) -> Mesh:
    n = len(m.vertices)
    edges = mesh_edges(m)
    edge_index = {(int(min(u, v)), int(max(u, v))): n + k for k, (u, v) in enumerate(edges.tolist())}
    mids = (m.vertices[edges[:, 0]] + m.vertices[edges[:, 1]]) / 2 if len(edges) else np.zeros((0, 3))
    centres = np.array([m.vertices[f].mean(axis=0) for f in m.faces]).reshape(-1, 3)
    c0 = n + len(edges)
    faces: list[list[int]] = []
    for fi, face in enumerate(m.faces):
        f = face.tolist()
        k = len(f)
        mid = [edge_index[(min(f[i], f[(i + 1) % k]), max(f[i], f[(i + 1) % k]))] for i in range(k)]
        centre = c0 + fi
        for i in range(k):
            quad = [f[i], mid[i], centre, mid[i - 1]]
            if k == 4:  # a quad's four as OpenSubdiv lays them out: a 2 × 2 grid
                quad = quad[-i:] + quad[:-i] if i else quad
            faces.append(quad)
    loose = [(u, edge_index[(min(u, v), max(u, v))]) for u, v in m.edges.tolist()]
    loose += [(edge_index[(min(u, v), max(u, v))], v) for u, v in m.edges.tolist()]
    sizes = np.full(len(faces), 4, dtype=np.int64)
    corners = np.array(faces, dtype=np.int64).reshape(-1)
    parts = np.repeat(m.face_part, m.face_sizes)
    edges_out = np.array(loose, dtype=np.int64).reshape(-1, 2) if loose else NO_EDGES
    return Mesh(np.concatenate([m.vertices, mids, centres]), sizes, corners, edges_out, parts, m.parts)


def subdivided_size(faces: int, corners: int, vertices: int, loose: int, level: int) -> tuple[int, int, int]:
    """An upper bound of (vertices, faces, corners) after `level` subdivisions."""
    if level <= 0:
        return vertices, faces, corners
    out_faces = corners * 4 ** (level - 1)
    return vertices + 2 * out_faces + corners + loose * 2**level, out_faces, 4 * out_faces


# ── convex hull ───────────────────────────────────────────────────────────────────────────────


def hull_points(geo: GeometrySet) -> F64:
    """The points a convex hull encloses: mesh vertices and curve points. Instances are not
    realized: Blender's Convex Hull keeps only its mesh, and instances alone give nothing
    (measured, 4.2 and 5.0)."""
    parts = [geo.mesh.vertices] if geo.mesh is not None else []
    parts += [s.points for s in geo.curves.splines] if geo.curves is not None else []
    return np.concatenate(parts) if parts else np.zeros((0, 3))


def convex_hull(geo: GeometrySet) -> GeometrySet:
    """Blender's Convex Hull: the hull's vertices (input points, unmoved) and its faces, coplanar
    triangles merged into one polygon as Blender's are (a cube's hull has 6 quads, measured).
    The hull is manifold3d's, imported here only (missing, it is PCG331 at the node)."""
    from proc3d.optional import require

    # Blender's points are float32, and its hull (Bullet's, in exact integer arithmetic) merges
    # only faces coplanar there: the evaluator tests coplanarity on the same float32 values.
    points = hull_points(geo).astype(np.float32).astype(np.float64)
    if len(points) < 4:
        return GeometrySet()
    manifold3d = require("manifold3d", "convex_hull in the reference evaluator")
    res = manifold3d.Manifold.hull_points(points.astype(np.float64)).to_mesh()
    tris = np.asarray(res.tri_verts, dtype=np.int64)
    hv = np.asarray(res.vert_properties, dtype=np.float64)[:, :3]
    if not len(tris):
        return GeometrySet()
    # The hull's vertices are input points: take them from the input, bit for bit.
    vertices = _snap(hv, points)
    return GeometrySet(mesh=_polygons(vertices, tris))


def _snap(hull: F64, points: F64) -> F64:
    out = hull.copy()
    for start in range(0, len(hull), 256):
        d = np.linalg.norm(hull[start : start + 256, None, :] - points[None, :, :], axis=2)
        out[start : start + 256] = points[d.argmin(axis=1)]
    return out


PLANAR = 1e-12  # relative: exactly coplanar in float32, up to float64 rounding


def _corners_only(v: F64, ring: list[int]) -> list[int]:
    """The ring without points on a straight edge between its neighbours (Bullet keeps only the
    hull's corners; manifold3d may keep a point on an edge)."""
    out = []
    for k, i in enumerate(ring):
        a, b = v[ring[k - 1]] - v[i], v[ring[(k + 1) % len(ring)]] - v[i]
        if float(np.linalg.norm(np.cross(a, b))) > PLANAR * float(np.linalg.norm(a) * np.linalg.norm(b)):
            out.append(i)
    return out


def _polygons(v: F64, tris: I64) -> Mesh:
    """Triangles of a convex hull grouped by plane, each group one convex polygon (outward)."""
    a, b, c = v[tris[:, 0]], v[tris[:, 1]], v[tris[:, 2]]
    normals = np.cross(b - a, c - a)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-30)
    scale = max(float(np.abs(v).max()), 1e-30)
    groups: list[tuple[F64, float, set[int]]] = []
    for t, nrm in enumerate(normals):
        off = float(nrm @ a[t])
        corners = v[tris[t]]
        for gn, goff, members in groups:
            if float(gn @ nrm) > 0.5 and float(np.abs(corners @ gn - goff).max()) <= PLANAR * scale:
                members.update(tris[t].tolist())
                break
        else:
            groups.append((nrm, off, set(tris[t].tolist())))
    faces: list[list[int]] = []
    for nrm, _, members in groups:
        idx = sorted(members)
        pts = v[idx]
        centre = pts.mean(axis=0)
        u = pts[0] - centre
        u /= max(float(np.linalg.norm(u)), 1e-30)
        w = np.cross(nrm, u)
        ang = [math.atan2(float((p - centre) @ w), float((p - centre) @ u)) for p in pts]
        ring = _corners_only(v, [idx[k] for k in np.argsort(ang)])  # counter-clockwise seen from outside
        # Which corner comes first rests on atan2 near ±pi, which differs in the last bit between
        # CPUs: start every ring at its lowest vertex, so the output is the same on every machine.
        first = ring.index(min(ring))
        faces.append(ring[first:] + ring[:first])
    sizes = np.array([len(f) for f in faces], dtype=np.int64)
    used = np.unique(np.concatenate([np.array(f) for f in faces]))
    remap = np.full(len(v), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    corners = remap[np.concatenate([np.array(f, dtype=np.int64) for f in faces])]
    return Mesh(v[used], sizes, corners, face_part=np.full(len(faces), -1, np.int64))


# ── mesh to curve ─────────────────────────────────────────────────────────────────────────────


def mesh_to_curve(geo: GeometrySet) -> GeometrySet:
    """Blender's Mesh to Curve (GEO_mesh_to_curve_convert.cc): the edges chained into poly splines.
    From each vertex, in index order, with other than two edges, a spline follows each of its
    unused edges through vertices of two edges until another vertex; what is left are loops,
    each started at its lowest vertex: cyclic splines. Vertices without edges are dropped."""
    m = geo.mesh
    if m is None:
        return GeometrySet()
    splines = tuple(Spline(m.vertices[list(c)], cyclic) for c, cyclic in chains(len(m.vertices), mesh_edges(m)))
    return GeometrySet(curves=Curves(splines)) if splines else GeometrySet()


def chains(n: int, edges: I64) -> list[tuple[list[int], bool]]:
    neighbors: list[list[int]] = [[] for _ in range(n)]
    for u, v in edges.tolist():
        neighbors[u].append(v)
        neighbors[v].append(u)
    unused = [len(x) for x in neighbors]
    out: list[tuple[list[int], bool]] = []

    def walk(last: int, current: int) -> int:
        a, b = neighbors[current]
        return b if a == last else a

    for start in range(n):
        if len(neighbors[start]) == 2 or unused[start] == 0:
            continue
        for nb in neighbors[start]:
            if unused[nb] == 0:
                continue
            chain, last, current = [start], start, nb
            while True:
                chain.append(current)
                unused[current] -= 1
                unused[last] -= 1
                if len(neighbors[current]) != 2:
                    break
                last, current = current, walk(last, current)
            out.append((chain, False))
    for start in range(n):
        if unused[start] != 2:
            continue
        chain, last, current = [start], start, neighbors[start][0]
        while current != start:
            chain.append(current)
            unused[current] -= 1
            unused[last] -= 1
            last, current = current, walk(last, current)
        out.append((chain, True))
    return out
