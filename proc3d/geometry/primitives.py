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
    z, y, x = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    surface = (x == 0) | (x == nx - 1) | (y == 0) | (y == ny - 1) | (z == 0) | (z == nz - 1)
    order = np.cumsum(surface.ravel()) - 1  # the running count of surface vertices, z-major
    v = np.where(surface.ravel(), order, -1).reshape(nz, ny, nx).transpose(2, 1, 0)  # v[x, y, z]
    verts = np.stack([xs[x[surface]], ys[y[surface]], zs[z[surface]]], axis=1)
    top, back, right = nz - 1, ny - 1, nx - 1

    def grid2(n_outer: int, n_inner: int) -> tuple[I64, I64]:
        outer, inner = np.meshgrid(np.arange(n_outer), np.arange(n_inner), indexing="ij")
        return outer.ravel(), inner.ravel()

    faces = _Faces()
    yy, xx = grid2(ny - 1, nx - 1)
    faces.add(np.stack([v[xx, yy, 0], v[xx, yy + 1, 0], v[xx + 1, yy + 1, 0], v[xx + 1, yy, 0]], axis=1))
    zz, xx = grid2(nz - 1, nx - 1)
    faces.add(np.stack([v[xx, 0, zz], v[xx + 1, 0, zz], v[xx + 1, 0, zz + 1], v[xx, 0, zz + 1]], axis=1))
    yy, xx = grid2(ny - 1, nx - 1)
    faces.add(np.stack([v[xx, yy, top], v[xx + 1, yy, top], v[xx + 1, yy + 1, top], v[xx, yy + 1, top]], axis=1))
    zz, xx = grid2(nz - 1, nx - 1)
    faces.add(np.stack([v[xx, back, zz], v[xx, back, zz + 1], v[xx + 1, back, zz + 1], v[xx + 1, back, zz]], axis=1))
    zz, yy = grid2(nz - 1, ny - 1)
    faces.add(np.stack([v[0, yy, zz], v[0, yy, zz + 1], v[0, yy + 1, zz + 1], v[0, yy + 1, zz]], axis=1))
    zz, yy = grid2(nz - 1, ny - 1)
    faces.add(
        np.stack([v[right, yy, zz], v[right, yy + 1, zz], v[right, yy + 1, zz + 1], v[right, yy, zz + 1]], axis=1)
    )
    return faces.mesh(verts)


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

    ring = np.arange(n)
    nxt = (ring + 1) % n
    faces = _Faces()
    # Top cap.
    if top_point:
        faces.add(np.stack([rings[0] + ring, rings[0] + nxt, np.full(n, apex_top)], axis=1))
    elif caps:
        inner = rings[0]
        if fill == "triangles":
            faces.add(np.stack([inner + ring, inner + nxt, np.full(n, top_center)], axis=1))
        else:
            faces.add((inner + ring)[None, :])
        faces.add(_ring_quads(rings[: fs - 1], rings[1:fs], n))
    # Sides.
    first = 0 if top_point else first_side
    faces.add(_ring_quads(rings[first:last_side], rings[first + 1 : last_side + 1], n))
    # Bottom cap.
    if bottom_point:
        rl = rings[last_side]
        faces.add(np.stack([rl + ring, np.full(n, apex_bottom), rl + nxt], axis=1))
    elif caps:
        faces.add(_ring_quads(rings[last_side : len(rings) - 1], rings[last_side + 1 :], n))
        inner = rings[-1]
        if fill == "triangles":
            faces.add(np.stack([inner + ring, np.full(n, bottom_center), inner + nxt], axis=1))
        else:
            faces.add((inner + ring[::-1])[None, :])
    return faces.mesh(np.concatenate(verts))


def _ring_quads(tops: list[int], bottoms: list[int], n: int) -> I64:
    """The quads between consecutive rings of n vertices: [a+i, b+i, b+i+1, a+i+1], ring by ring."""
    a = np.asarray(tops, dtype=np.int64)[:, None]
    b = np.asarray(bottoms, dtype=np.int64)[:, None]
    i = np.arange(n)[None, :]
    j = (i + 1) % n
    out: I64 = np.stack([a + i, b + i, b + j, a + j], axis=-1).reshape(-1, 4)
    return out


class _Faces:
    """Faces collected as blocks of equal size (K×n arrays), in order: vectorised, a million
    faces take milliseconds where lists of lists took seconds."""

    def __init__(self) -> None:
        self.blocks: list[I64] = []

    def add(self, block: I64) -> None:
        if block.size:
            self.blocks.append(np.asarray(block, dtype=np.int64))

    def mesh(self, verts: F64, edges: I64 | None = None) -> GeometrySet:
        sizes = np.concatenate([np.full(len(b), b.shape[1], np.int64) for b in self.blocks]) if self.blocks else None
        corners = np.concatenate([b.ravel() for b in self.blocks]) if self.blocks else None
        n = 0 if sizes is None else len(sizes)
        mesh = Mesh(
            verts.astype(np.float64),
            sizes if sizes is not None else np.zeros(0, np.int64),
            corners if corners is not None else np.zeros(0, np.int64),
            edges if edges is not None else NO_EDGES,
            np.full(n, -1, np.int64),
        )
        return GeometrySet(mesh=mesh)


def uv_sphere(radius: float, segments: int, rings: int) -> GeometrySet:
    verts = [np.array([[0.0, 0.0, radius]])]
    theta = (np.arange(segments) + 1) * (2 * math.pi / segments)
    for r in range(1, rings):
        phi = r * math.pi / rings
        s = math.sin(phi) * radius
        verts.append(np.stack([s * np.cos(theta), s * np.sin(theta), np.full(segments, math.cos(phi) * radius)], 1))
    verts.append(np.array([[0.0, 0.0, -radius]]))
    bottom = 1 + (rings - 1) * segments
    seg = np.arange(segments)
    faces = _Faces()
    faces.add(np.stack([np.zeros(segments, np.int64), 1 + seg, 1 + (seg + 1) % segments], axis=1))
    starts = [1 + r * segments for r in range(rings - 1)]
    faces.add(_ring_quads(starts[:-1], starts[1:], segments))
    last = starts[-1]
    faces.add(np.stack([np.full(segments, bottom), last + (seg + 1) % segments, last + seg], axis=1))
    return faces.mesh(np.concatenate(verts))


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


def arc(radius: float, start: float, sweep: float, resolution: int, connect_center: bool, invert: bool) -> GeometrySet:
    """Blender's Arc in Radius mode: `resolution` points from `start` over `sweep` (radians); the
    centre, when connected, is one more point and closes the curve."""
    if invert:
        sweep = -(2 * math.pi - sweep)
    theta = np.arange(resolution) * (sweep / (resolution - 1)) + start
    pts = np.stack([radius * np.cos(theta), radius * np.sin(theta), np.zeros(resolution)], axis=1)
    if connect_center:
        pts = np.concatenate([pts, np.zeros((1, 3))])
    return GeometrySet(curves=Curves((Spline(pts, connect_center),)))


def curve_line(start: Vec, end: Vec) -> GeometrySet:
    return GeometrySet(curves=Curves((Spline(np.array([start, end], dtype=np.float64), False),)))


def spiral_points(resolution: int, rotations: float) -> int:
    """How many segments Blender's Spiral has: resolution × rotations truncated, in float32 as Blender
    computes it, and at least one. The curve has one point more."""
    return max(int(np.float32(resolution) * np.float32(rotations)), 1)


def spiral(
    resolution: int, rotations: float, start_radius: float, end_radius: float, height: float, reverse: bool
) -> GeometrySet:
    """Blender's Spiral: equal steps of angle, radius and height from (start_radius, 0, 0); the angle
    goes clockwise (seen from +Z) unless `reverse`. No turn, no curve."""
    if rotations <= 0:
        return GeometrySet()
    n = spiral_points(resolution, rotations)
    i = np.arange(n + 1)
    theta = i * ((2 * math.pi * rotations) / n * (1.0 if reverse else -1.0))
    radius = start_radius + i * ((end_radius - start_radius) / n)
    pts = np.stack([radius * np.cos(theta), radius * np.sin(theta), i * (height / n)], axis=1)
    return GeometrySet(curves=Curves((Spline(pts, False),)))


def star(points: int, inner_radius: float, outer_radius: float, twist: float) -> GeometrySet:
    """Blender's Star: a closed curve through an outer point, then an inner one half a step (plus
    `twist`, radians) further, `points` times around from +X."""
    step = 2 * math.pi / points
    outer = np.arange(points) * step
    inner = outer + step * 0.5 + twist
    angles = np.stack([outer, inner], axis=1).ravel()
    radii = np.tile([outer_radius, inner_radius], points)
    pts = np.stack([radii * np.cos(angles), radii * np.sin(angles), np.zeros(2 * points)], axis=1)
    return GeometrySet(curves=Curves((Spline(pts, True),)))


def quadratic_bezier(resolution: int, start: Vec, middle: Vec, end: Vec) -> GeometrySet:
    """Blender's Quadratic Bézier: `resolution` + 1 points at equal steps of the parameter, each the
    mix of the two mixes (start to middle, middle to end) at that step."""
    t = (np.arange(resolution + 1) * (1.0 / resolution))[:, None]
    p1, p2, p3 = (np.asarray(v, dtype=np.float64) for v in (start, middle, end))
    q1, q2 = p1 + (p2 - p1) * t, p2 + (p3 - p2) * t
    return GeometrySet(curves=Curves((Spline(q1 + (q2 - q1) * t, False),)))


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
    as sets in the conformance tests. Vectorised: a vertex is its weights on the 12 corners, the
    faces' shared vertices are found with one np.unique, numbered in order of first appearance."""
    base = _ICO_VERTS / 200.0
    n = 2 ** (subdivisions - 1)
    # The (i, j) points of one face's triangular grid, i outer and j inner, j ≤ n - i.
    gi = np.concatenate([np.full(n + 1 - k, k) for k in range(n + 1)])
    gj = np.concatenate([np.arange(n + 1 - k) for k in range(n + 1)])
    per = len(gi)
    corners = np.asarray(_ICO_FACES, dtype=np.int64)
    weights = np.zeros((20 * per, 12), dtype=np.int64)
    rows, ti, tj = np.arange(20 * per), np.tile(gi, 20), np.tile(gj, 20)
    weights[rows, np.repeat(corners[:, 0], per)] += n - ti - tj
    weights[rows, np.repeat(corners[:, 1], per)] += ti
    weights[rows, np.repeat(corners[:, 2], per)] += tj
    _, first, inverse = np.unique(weights, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    index = rank[inverse.ravel()]  # the vertex of each face's (i, j), faces in order
    unique = weights[first[order]]
    points = np.zeros((len(unique), 3))
    for v in range(12):  # corner by corner, as the weighted sum was always added up
        points = points + base[v] * unique[:, v : v + 1]
    points = points / n
    if n > 1:  # onto the sphere; np.dot per point keeps the norm bit for bit what it always was
        points = points / np.sqrt(np.array([np.dot(q, q) for q in points]))[:, None]
    at = np.full((n + 1, n + 1), -1, dtype=np.int64)
    at[gi, gj] = np.arange(per)
    i = np.concatenate([np.full(n - k, k) for k in range(n)])
    j = np.concatenate([np.arange(n - k) for k in range(n)])
    up = i + j < n - 1  # each (i, j) gives a triangle, and then a second one where it fits
    tris = []
    for f in range(20):
        g = index[f * per : (f + 1) * per]
        down_tri = np.stack([g[at[i, j]], g[at[i + 1, j]], g[at[i, j + 1]]], axis=1)
        up_tri = np.stack([g[at[i + 1, j]], g[at[i + 1, j + 1]], g[at[i, j + 1]]], axis=1)
        pairs = np.stack([down_tri, up_tri], axis=1).reshape(-1, 3)
        tris.append(pairs[np.stack([np.ones_like(up), up], axis=1).ravel()])
    faces = _Faces()
    faces.add(np.concatenate(tris))
    return faces.mesh(points * radius)
