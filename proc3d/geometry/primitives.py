"""Mesh and curve primitives, with Blender 5.0's vertex order, face order and winding.

Each function was matched against Blender's own node (tests/test_conformance.py builds the same
node in bpy and compares vertex for vertex). Angles are computed in float64; Blender uses float32,
hence the 1e-5 tolerance of the comparisons.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from proc3d.geometry.data import F64, I64, NO_EDGES, Curves, GeometrySet, Mesh, Spline

Vec = tuple[float, float, float]


def _mesh(verts: list[F64] | F64, faces: list[list[int]] | list[I64], edges: I64 | None = None) -> GeometrySet:
    v = np.concatenate(verts) if isinstance(verts, list) else verts
    sizes = np.array([len(f) for f in faces], dtype=np.int64)
    corners = np.concatenate([np.asarray(f, dtype=np.int64) for f in faces]) if faces else np.zeros(0, np.int64)
    e = edges if edges is not None else NO_EDGES
    return GeometrySet(mesh=Mesh(v.astype(np.float64), sizes, corners, e, np.full(len(faces), -1, np.int64)))


def _ring(n: int, radius: float, z: float) -> F64:
    a = np.arange(n) * (2 * math.pi / n)
    return np.stack([radius * np.cos(a), radius * np.sin(a), np.full(n, z)], axis=1)


def cube(size: Vec, nx: int, ny: int, nz: int) -> GeometrySet:
    """Blender's cube: with an axis of one vertex it is a grid in the other two (turned into their
    plane), with two such axes a line, with three a single point."""
    flat = [k for k, n in enumerate((nx, ny, nz)) if n == 1]
    if len(flat) == 3:
        return line(1, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    if len(flat) == 2:
        (axis,) = {0, 1, 2} - set(flat)
        n = (nx, ny, nz)[axis]
        start, delta = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        start[axis], delta[axis] = -size[axis] / 2, size[axis] / (n - 1)
        return line(n, (start[0], start[1], start[2]), (delta[0], delta[1], delta[2]))
    if flat == [2]:
        return grid(size[0], size[1], nx, ny)
    if flat == [1]:  # the XZ plane: a grid turned 90° about X, (x, y, 0) -> (x, 0, y)
        g = grid(size[0], size[2], nx, nz)
        return _with_positions(g, lambda v: np.stack([v[:, 0], -v[:, 2], v[:, 1]], axis=1))
    if flat == [0]:  # the YZ plane: a grid of (z, y) turned 90° about Y, (x, y, 0) -> (0, y, -x)
        g = grid(size[2], size[1], nz, ny)
        return _with_positions(g, lambda v: np.stack([v[:, 2], v[:, 1], -v[:, 0]], axis=1))
    # Surface vertices only, z-major then y then x; faces bottom, front, top, back, left, right.
    xs = np.linspace(-size[0] / 2, size[0] / 2, nx)
    ys = np.linspace(-size[1] / 2, size[1] / 2, ny)
    zs = np.linspace(-size[2] / 2, size[2] / 2, nz)
    index = -np.ones((nx, ny, nz), dtype=np.int64)
    verts: list[tuple[float, float, float]] = []
    for z in range(nz):
        for y in range(ny):
            for x in range(nx):
                if x in (0, nx - 1) or y in (0, ny - 1) or z in (0, nz - 1):
                    index[x, y, z] = len(verts)
                    verts.append((xs[x], ys[y], zs[z]))
    v = index
    top, back, right = nz - 1, ny - 1, nx - 1
    faces: list[list[int]] = []
    faces += [
        [v[x, y, 0], v[x, y + 1, 0], v[x + 1, y + 1, 0], v[x + 1, y, 0]] for y in range(ny - 1) for x in range(nx - 1)
    ]
    faces += [
        [v[x, 0, z], v[x + 1, 0, z], v[x + 1, 0, z + 1], v[x, 0, z + 1]] for z in range(nz - 1) for x in range(nx - 1)
    ]
    faces += [
        [v[x, y, top], v[x + 1, y, top], v[x + 1, y + 1, top], v[x, y + 1, top]]
        for y in range(ny - 1)
        for x in range(nx - 1)
    ]
    faces += [
        [v[x, back, z], v[x, back, z + 1], v[x + 1, back, z + 1], v[x + 1, back, z]]
        for z in range(nz - 1)
        for x in range(nx - 1)
    ]
    faces += [
        [v[0, y, z], v[0, y, z + 1], v[0, y + 1, z + 1], v[0, y + 1, z]] for z in range(nz - 1) for y in range(ny - 1)
    ]
    faces += [
        [v[right, y, z], v[right, y + 1, z], v[right, y + 1, z + 1], v[right, y, z + 1]]
        for z in range(nz - 1)
        for y in range(ny - 1)
    ]
    return _mesh(np.array(verts, dtype=np.float64), [[int(i) for i in f] for f in faces])


def cone(
    r_top: float, r_bottom: float, depth: float, n: int, side: int, fill_segs: int, fill: str, z_bottom: float
) -> GeometrySet:
    """Blender's cylinder/cone: rings from the top down, caps as n-gons, fans or nothing."""
    top_point, bottom_point = r_top == 0, r_bottom == 0
    if top_point and bottom_point:  # Blender makes a line down the axis: side + 1 points, no faces
        z = z_bottom + depth - depth * np.arange(side + 1) / side
        axis = np.stack([np.zeros(side + 1), np.zeros(side + 1), z], axis=1)
        return _mesh(axis, [], np.stack([np.arange(side), np.arange(1, side + 1)], axis=1).astype(np.int64))
    z_top = z_bottom + depth
    caps = fill != "none"
    fs = fill_segs if caps else 1
    verts: list[F64] = []
    rings: list[int] = []  # start index of each full ring, top to bottom
    count = 0

    def add(block: F64) -> int:
        nonlocal count
        verts.append(block)
        start = count
        count += len(block)
        return start

    top_center = bottom_center = -1
    if top_point:
        apex_top = add(np.array([[0.0, 0.0, z_top]]))
    else:
        if caps and fill == "triangles":
            top_center = add(np.array([[0.0, 0.0, z_top]]))
        for i in range(1, fs):  # inner fill rings, small to large
            rings.append(add(_ring(n, r_top * i / fs, z_top)))
        rings.append(add(_ring(n, r_top, z_top)))
    first_side = len(rings) - 1 if not top_point else -1
    for s in range(1, side):
        t = s / side
        rings.append(add(_ring(n, r_top + (r_bottom - r_top) * t, z_top - depth * t)))
    if not bottom_point:
        rings.append(add(_ring(n, r_bottom, z_bottom)))
        last_side = len(rings) - 1
        for i in range(fs - 1, 0, -1):  # inner fill rings, large to small
            rings.append(add(_ring(n, r_bottom * i / fs, z_bottom)))
        if caps and fill == "triangles":
            bottom_center = add(np.array([[0.0, 0.0, z_bottom]]))
    else:
        last_side = len(rings) - 1
        apex_bottom = add(np.array([[0.0, 0.0, z_bottom]]))

    def nxt(i: int) -> int:
        return (i + 1) % n

    faces: list[list[int]] = []
    # Top cap.
    if top_point:
        r0 = rings[0]
        faces += [[r0 + i, r0 + nxt(i), apex_top] for i in range(n)]
    elif caps:
        inner = rings[0]
        if fill == "triangles":
            faces += [[inner + i, inner + nxt(i), top_center] for i in range(n)]
        else:
            faces.append([inner + i for i in range(n)])
        for k in range(fs - 1):
            a, b = rings[k], rings[k + 1]
            faces += [[a + i, b + i, b + nxt(i), a + nxt(i)] for i in range(n)]
    # Sides.
    start = 0 if top_point else first_side
    for k in range(start, last_side):
        a, b = rings[k], rings[k + 1]
        faces += [[a + i, b + i, b + nxt(i), a + nxt(i)] for i in range(n)]
    # Bottom cap.
    if bottom_point:
        rl = rings[last_side]
        faces += [[rl + i, apex_bottom, rl + nxt(i)] for i in range(n)]
    elif caps:
        for k in range(last_side, len(rings) - 1):
            a, b = rings[k], rings[k + 1]
            faces += [[a + i, b + i, b + nxt(i), a + nxt(i)] for i in range(n)]
        inner = rings[-1]
        if fill == "triangles":
            faces += [[inner + i, bottom_center, inner + nxt(i)] for i in range(n)]
        else:
            faces.append([inner + i for i in range(n - 1, -1, -1)])
    return _mesh(verts, faces)


def uv_sphere(radius: float, segments: int, rings: int) -> GeometrySet:
    verts = [np.array([[0.0, 0.0, radius]])]
    theta = (np.arange(segments) + 1) * (2 * math.pi / segments)
    for r in range(1, rings):
        phi = r * math.pi / rings
        s = math.sin(phi) * radius
        verts.append(np.stack([s * np.cos(theta), s * np.sin(theta), np.full(segments, math.cos(phi) * radius)], 1))
    verts.append(np.array([[0.0, 0.0, -radius]]))
    bottom = 1 + (rings - 1) * segments

    def ring(r: int, s: int) -> int:
        return 1 + r * segments + s % segments

    faces: list[list[int]] = [[0, ring(0, s), ring(0, s + 1)] for s in range(segments)]
    for r in range(rings - 2):
        faces += [[ring(r, s), ring(r + 1, s), ring(r + 1, s + 1), ring(r, s + 1)] for s in range(segments)]
    faces += [[bottom, ring(rings - 2, s + 1), ring(rings - 2, s)] for s in range(segments)]
    return _mesh(verts, faces)


def grid(size_x: float, size_y: float, nx: int, ny: int) -> GeometrySet:
    # One vertex along an axis sits at 0 (Blender's step is 0 there), and the grid is then a line
    # of loose edges; vertex i, j is at index i * ny + j, as Blender numbers them.
    x = np.linspace(-size_x / 2, size_x / 2, nx) if nx > 1 else np.zeros(1)
    y = np.linspace(-size_y / 2, size_y / 2, ny) if ny > 1 else np.zeros(1)
    xx, yy = np.meshgrid(x, y, indexing="ij")
    verts = np.stack([xx.ravel(), yy.ravel(), np.zeros(nx * ny)], axis=1)
    if nx == 1 or ny == 1:
        n = nx * ny
        edges = np.stack([np.arange(n - 1), np.arange(1, n)], axis=1).astype(np.int64) if n > 1 else None
        return _mesh(verts, [], edges)
    i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="ij")
    base = (i * ny + j).ravel()
    quads = np.stack([base, base + ny, base + ny + 1, base + 1], axis=1)
    return _quads(verts, quads)


def _quads(verts: F64, quads: I64) -> GeometrySet:
    """A mesh of quads given as an F×4 array (vectorised: a million faces in milliseconds)."""
    n = len(quads)
    sizes = np.full(n, 4, dtype=np.int64)
    mesh = Mesh(verts.astype(np.float64), sizes, quads.astype(np.int64).ravel(), NO_EDGES, np.full(n, -1, np.int64))
    return GeometrySet(mesh=mesh)


def _with_positions(geo: GeometrySet, move: Callable[[F64], F64]) -> GeometrySet:
    assert geo.mesh is not None
    return GeometrySet(mesh=geo.mesh.with_vertices(move(geo.mesh.vertices)))


def circle(radius: float, n: int, fill: str) -> GeometrySet:
    ring = _ring(n, radius, 0.0)
    if fill == "ngon":
        return _mesh(ring, [list(range(n))])
    if fill == "triangles":
        return _mesh([ring, np.zeros((1, 3))], [[i, (i + 1) % n, n] for i in range(n)])
    edges = np.stack([np.arange(n), (np.arange(n) + 1) % n], axis=1)
    return _mesh(ring, [], edges)


def line(count: int, start: Vec, offset: Vec) -> GeometrySet:
    verts = np.asarray(start, dtype=np.float64) + np.arange(count)[:, None] * np.asarray(offset, dtype=np.float64)
    edges = np.stack([np.arange(count - 1), np.arange(1, count)], axis=1) if count > 1 else None
    return _mesh(verts, [], edges)


def rectangle(width: float, height: float) -> GeometrySet:
    w, h = width / 2, height / 2
    pts = np.array([[w, h, 0], [-w, h, 0], [-w, -h, 0], [w, -h, 0]], dtype=np.float64)
    return GeometrySet(curves=Curves((Spline(pts, True),)))


def curve_circle(radius: float, resolution: int) -> GeometrySet:
    return GeometrySet(curves=Curves((Spline(_ring(resolution, radius, 0.0), True),)))


def curve_line(start: Vec, end: Vec) -> GeometrySet:
    return GeometrySet(curves=Curves((Spline(np.array([start, end], dtype=np.float64), False),)))


# Blender's icosahedron (bmesh's icovert table, for radius 200): a vertex at each pole.
_ICO_VERTS = np.array(
    [
        [0.0, 0.0, -200.0],
        [144.72, -105.144, -89.443],
        [-55.277, -170.128, -89.443],
        [-178.885, 0.0, -89.443],
        [-55.277, 170.128, -89.443],
        [144.72, 105.144, -89.443],
        [55.277, -170.128, 89.443],
        [-144.72, -105.144, 89.443],
        [-144.72, 105.144, 89.443],
        [55.277, 170.128, 89.443],
        [178.885, 0.0, 89.443],
        [0.0, 0.0, 200.0],
    ]
)
_ICO_FACES = [
    [0, 1, 2], [1, 0, 5], [0, 2, 3], [0, 3, 4], [0, 4, 5],
    [1, 5, 10], [2, 1, 6], [3, 2, 7], [4, 3, 8], [5, 4, 9],
    [1, 10, 6], [2, 6, 7], [3, 7, 8], [4, 8, 9], [5, 9, 10],
    [6, 10, 11], [7, 6, 11], [8, 7, 11], [9, 8, 11], [10, 9, 11],
]  # fmt: skip


def ico_sphere(radius: float, subdivisions: int) -> GeometrySet:
    """Blender's icosphere: each icosahedron face split into n² triangles (n = 2^(subdivisions-1))
    at once, every vertex pushed onto the sphere; subdivisions = 1 keeps bmesh's raw table.

    Same vertices and faces as Blender's (measured: within 3e-6), not in Blender's order: compared
    as sets in the conformance tests."""
    base = _ICO_VERTS / 200.0
    n = 2 ** (subdivisions - 1)
    index: dict[tuple[tuple[int, int], ...], int] = {}
    verts: list[F64] = []

    def vertex(weights: dict[int, int]) -> int:
        key = tuple(sorted((v, w) for v, w in weights.items() if w))
        if key not in index:
            p = sum(base[v] * w for v, w in key) / n
            verts.append(p / np.linalg.norm(p) if n > 1 else p)
            index[key] = len(verts) - 1
        return index[key]

    faces: list[list[int]] = []
    for a, b, c in _ICO_FACES:
        grid = {}
        for i in range(n + 1):
            for j in range(n + 1 - i):
                grid[i, j] = vertex({a: n - i - j, b: i, c: j})
        for i in range(n):
            for j in range(n - i):
                faces.append([grid[i, j], grid[i + 1, j], grid[i, j + 1]])
                if i + j < n - 1:
                    faces.append([grid[i + 1, j], grid[i + 1, j + 1], grid[i, j + 1]])
    return _mesh(np.array(verts, dtype=np.float64) * radius, faces)
