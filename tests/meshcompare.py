"""Comparing a mesh from Blender with the reference evaluator's (shared by the round-trip tests).

Tolerances: positions within ATOL (Blender is float32); for programs whose nodes the evaluator
numbers differently (ORDER_FREE) vertices are compared as sets and faces by size; booleans
(BY_VOLUME) by bounds and enclosed volume.
"""

from __future__ import annotations

import numpy as np
import pytest

from proc3d.geometry.data import Mesh
from proc3d.geometry.evaluate import prepare
from proc3d.ir.core import Program

ATOL = 1e-5
VOLUME_RTOL = 1e-4
# Merge by Distance picks a cluster's vertex through Blender's KD-tree, Subdivide Mesh numbers
# through OpenSubdiv and Blender's edge order: compared as sets.
ORDER_FREE = {"extrude", "fill", "ico_sphere", "merge_by_distance", "subdivide_mesh"}
# Convex Hull (Bullet's, exact on Blender's float32 points) decides at the last ulp whether two
# triangles are coplanar and whether a point on an edge is a corner: Blender's quad is two
# triangles where its float32 sines are not mirrored bit for bit. So a hull is compared by bounds,
# volume and area (VOLUME_RTOL), and each of its vertices must be one of Blender's (within ATOL);
# Blender may keep a point that lies on an edge, within float32 noise.
HULL = {"convex_hull"}
# Blender 4.2's hull does not give back the input points: its vertices come out of Bullet's
# quantized coordinates, up to 2e-4 of the size away (measured: a hexagon's 0.5 is 0.4998). 5.0's
# are the input points, as the evaluator's are. Against 4.2, a hull is within 1e-3 of its size.
HULL_RTOL_42 = 1e-3


BY_VOLUME = {"boolean"}


def uses(prog: Program, names: set[str]) -> bool:
    return any(op.name in names for op in prepare(prog).body)


def nearest(a: np.ndarray, b: np.ndarray) -> float:
    """The largest distance from a point of `a` to its nearest point of `b`."""
    worst = 0.0
    for start in range(0, len(a), 512):
        d = np.linalg.norm(a[start : start + 512, None, :] - b[None, :, :], axis=2)
        worst = max(worst, float(d.min(axis=1).max()))
    return worst


def volume(vertices: np.ndarray, sizes: np.ndarray, corners: np.ndarray) -> float:
    # Fan triangles give the exact signed volume even for non-convex planar polygons.
    total, start = 0.0, 0
    for n in sizes:
        f = vertices[corners[start : start + n]]
        start += n
        for k in range(1, n - 1):
            total += float(np.dot(f[0], np.cross(f[k], f[k + 1])))
    return total / 6


def area(vertices: np.ndarray, sizes: np.ndarray, corners: np.ndarray) -> float:
    from proc3d.geometry.data import Mesh, triangulate

    tri = vertices[triangulate(Mesh(vertices, np.asarray(sizes), np.asarray(corners)))]
    return float(np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum() / 2)


def assert_same(prog: Program, ours: Mesh, theirs: dict[str, np.ndarray], where: str, blender42: bool = False) -> None:
    """`blender42`: `theirs` comes from Blender 4.2 (Infinigen's, or BPY_VERSION=4.2.0)."""
    tv = theirs["vertices"]
    if uses(prog, BY_VOLUME):
        np.testing.assert_allclose(ours.vertices.min(0), tv.min(0), atol=ATOL, err_msg=where)
        np.testing.assert_allclose(ours.vertices.max(0), tv.max(0), atol=ATOL, err_msg=where)
        mine = volume(ours.vertices, ours.face_sizes, ours.corners)
        blender = volume(tv, theirs["face_sizes"], theirs["corners"])
        assert mine == pytest.approx(blender, rel=VOLUME_RTOL), where
        return
    if uses(prog, HULL):
        size = float(np.linalg.norm(tv.max(0) - tv.min(0))) if len(tv) else 1.0
        atol, rtol = (HULL_RTOL_42 * size, HULL_RTOL_42) if blender42 else (ATOL, VOLUME_RTOL)
        np.testing.assert_allclose(ours.vertices.min(0), tv.min(0), atol=atol, err_msg=where)
        np.testing.assert_allclose(ours.vertices.max(0), tv.max(0), atol=atol, err_msg=where)
        mine = volume(ours.vertices, ours.face_sizes, ours.corners)
        blender = volume(tv, theirs["face_sizes"], theirs["corners"])
        assert mine == pytest.approx(blender, rel=rtol), where
        assert area(ours.vertices, ours.face_sizes, ours.corners) == pytest.approx(
            area(tv, theirs["face_sizes"], theirs["corners"]), rel=rtol
        ), where
        assert nearest(ours.vertices, tv) < atol, where
        return
    assert len(ours.vertices) == len(tv), where
    assert len(ours.face_sizes) == len(theirs["face_sizes"]), where
    if uses(prog, ORDER_FREE):
        assert nearest(ours.vertices, tv) < ATOL, where
        assert nearest(tv, ours.vertices) < ATOL, where
        assert sorted(ours.face_sizes.tolist()) == sorted(theirs["face_sizes"].tolist()), where
    else:
        np.testing.assert_allclose(ours.vertices, tv, atol=ATOL, err_msg=where)
        assert ours.face_sizes.tolist() == theirs["face_sizes"].tolist(), where
        assert ours.corners.tolist() == theirs["corners"].tolist(), where


# ── solids (the OpenSCAD round trip) ─────────────────────────────────────────────────────────


def components(mesh: Mesh) -> list[np.ndarray]:
    """The faces of each connected piece, as triangle index arrays (pieces share no vertex)."""
    from proc3d.geometry.data import triangulate

    tris = triangulate(mesh).astype(np.int64)
    parent = list(range(len(mesh.vertices)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for x, y, z in tris.tolist():
        rx, ry, rz = find(x), find(y), find(z)
        parent[ry] = rx
        parent[find(rz)] = rx
    roots = np.array([find(i) for i in tris[:, 0].tolist()])
    return [tris[roots == r] for r in np.unique(roots)]


def close_holes(tris: np.ndarray) -> np.ndarray:
    """The triangles with each boundary loop capped by a fan. Blender's Extrude Mesh moves the
    faces it extrudes, leaving the base open; OpenSCAD's linear_extrude is a closed prism: the
    comparison closes the base (a flat loop, the outline of the faces that moved)."""
    directed = {(u, v) for a, b, c in tris.tolist() for u, v in ((a, b), (b, c), (c, a))}
    nxt = {u: v for u, v in directed if (v, u) not in directed}
    caps = []
    while nxt:
        start, loop = next(iter(nxt)), []
        u = start
        while u in nxt:
            loop.append(u)
            u = nxt.pop(u)
        caps += [[loop[0], loop[i + 1], loop[i]] for i in range(1, len(loop) - 1)]
    return np.concatenate([tris, np.array(caps, dtype=np.int64).reshape(-1, 3)])


def solid(mesh: Mesh):
    """The solid a mesh's closed pieces enclose together: their union, as OpenSCAD's implicit union
    of a join makes it (manifold3d)."""
    import manifold3d

    pieces = []
    # Coordinates within 1e-6 of each other are made equal, axis by axis: Blender's float32 leaves
    # touching parts an ulp apart, which a union keeps as a sliver of inner faces.
    vertices = mesh.vertices.copy()
    for axis in range(3 if len(vertices) else 0):
        values, inverse = np.unique(vertices[:, axis], return_inverse=True)
        starts = np.concatenate([[True], np.diff(values) > 1e-6])
        vertices[:, axis] = values[np.flatnonzero(starts)[np.cumsum(starts) - 1]][inverse]
    for tris in components(mesh):
        # Closed first: the signed volume of an open piece (an extrusion's missing base) depends on
        # where it is, and one far below the origin read as inside out.
        tris = close_holes(tris)
        if triangle_volume(vertices, tris) < 0:  # inside out (flip_faces): a solid has no face direction
            tris = tris[:, ::-1]
        # Doubles: touching parts (a mattress on its frame) must meet exactly, or a sliver of
        # inner faces stays between them.
        m = manifold3d.Mesh64(vert_properties=vertices, tri_verts=tris.astype(np.uint64))
        m.merge()
        pieces.append(manifold3d.Manifold(m))
    out = manifold3d.Manifold.batch_boolean(pieces, manifold3d.OpType.Add) if pieces else manifold3d.Manifold()
    res = out.to_mesh64()
    return np.asarray(res.vert_properties, dtype=np.float64)[:, :3], np.asarray(res.tri_verts, dtype=np.int64)


def triangle_distances(points: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Distance from each point to the nearest of the triangles (n × 3 × 3), by brute force in
    chunks (Ericson's closest point on a triangle; trimesh's needs rtree, which is not installed)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    ab, ac = b - a, c - a
    best = np.full(len(points), np.inf)
    for start in range(0, len(points), 256):
        p = points[start : start + 256, None, :]
        ap = p - a
        d1, d2 = (ab * ap).sum(-1), (ac * ap).sum(-1)
        bp = p - b
        d3, d4 = (ab * bp).sum(-1), (ac * bp).sum(-1)
        cp = p - c
        d5, d6 = (ab * cp).sum(-1), (ac * cp).sum(-1)
        va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
        denom = va + vb + vc
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.where(denom != 0, vb / denom, 0.0)
            w = np.where(denom != 0, vc / denom, 0.0)
        closest = a + ab * v[..., None] + ac * w[..., None]  # inside the face
        # Outside: the nearest point is on an edge; clamp to each edge and take the nearest.
        cands = [closest]
        for s, e in ((a, b), (b, c), (c, a)):
            se = e - s
            t = np.clip(((p - s) * se).sum(-1) / np.maximum((se * se).sum(-1), 1e-30), 0, 1)
            cands.append(s + se * t[..., None])
        inside = (va >= 0) & (vb >= 0) & (vc >= 0)
        dist = [np.linalg.norm(p - q, axis=-1) for q in cands]
        face = np.where(inside, dist[0], np.inf)
        d = np.minimum.reduce([face, dist[1], dist[2], dist[3]])
        best[start : start + 256] = d.min(axis=1)
    return best


def chamfer(va: np.ndarray, ta: np.ndarray, vb: np.ndarray, tb: np.ndarray, samples: int = 2000) -> float:
    """Symmetric Chamfer distance: the mean distance from points sampled on each surface to the
    other surface, averaged over both directions (seeded, so repeatable)."""
    rng = np.random.default_rng(0)

    def sample(v: np.ndarray, t: np.ndarray) -> np.ndarray:
        tri = v[t]
        area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        pick = rng.choice(len(t), size=samples, p=area / area.sum())
        r1, r2 = rng.random(samples), rng.random(samples)
        flip = r1 + r2 > 1
        r1, r2 = np.where(flip, 1 - r1, r1), np.where(flip, 1 - r2, r2)
        x = tri[pick]
        return x[:, 0] + (x[:, 1] - x[:, 0]) * r1[:, None] + (x[:, 2] - x[:, 0]) * r2[:, None]

    ab = triangle_distances(sample(va, ta), vb[tb]).mean()
    ba = triangle_distances(sample(vb, tb), va[ta]).mean()
    return float((ab + ba) / 2)


def triangle_volume(v: np.ndarray, t: np.ndarray) -> float:
    tri = v[t]
    return float(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6)


# The round-trip tolerances of the issue: bounds within 1e-4, volume within 1e-3 relative,
# symmetric Chamfer distance within 1e-3 of the bounding diagonal.
SOLID_BOUNDS_ATOL = 1e-4
SOLID_VOLUME_RTOL = 1e-3
CHAMFER_RDIAG = 1e-3


def surface_gaps(
    ref: tuple[np.ndarray, np.ndarray],
    theirs: tuple[np.ndarray, np.ndarray],
    bounds: bool = True,
    volume_atol: float = 0.0,
    samples: int = 2000,
) -> tuple[list[str], float]:
    """What differs between the reference surface and a tool's (vertices, triangles) beyond the
    round-trip tolerances, and the Chamfer distance measured, as a fraction of the diagonal.
    Shared by the round-trip tests and tools/fidelity.py."""
    (rv, rt), (ov, ot) = ref, theirs
    if not len(rt) or not len(ot):
        return ([] if len(rt) == len(ot) else ["one side is empty"]), 0.0
    gaps = []
    if bounds:
        gap = float(max(np.abs(ov.min(0) - rv.min(0)).max(), np.abs(ov.max(0) - rv.max(0)).max()))
        if gap > SOLID_BOUNDS_ATOL:
            gaps.append(f"bounds {gap:.1e}")
    va, vb = triangle_volume(ov, ot), triangle_volume(rv, rt)
    if abs(va - vb) > max(SOLID_VOLUME_RTOL * abs(vb), volume_atol):
        gaps.append(f"volume {va:.6g} vs {vb:.6g}")
    dev = chamfer(rv, rt, ov, ot, samples) / float(np.linalg.norm(rv.max(0) - rv.min(0)))
    if dev > CHAMFER_RDIAG:
        gaps.append(f"chamfer {dev:.1e} of the diagonal")
    return gaps, dev
