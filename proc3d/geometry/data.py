"""Geometry values of the reference evaluator: meshes, curves, instances, and sets of them.

A `GeometrySet` mirrors Blender's: at most one mesh, one curve collection and one list of
instances. Arrays are float64 and immutable by convention (kernels build new arrays), so a value
can be cached and shared between evaluations.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from proc3d.geometry.topology import IdentityCache

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


# One shared "no loose edges" array: topology caches key on array identity, so a fresh empty array
# per mesh would defeat them.
NO_EDGES: I64 = np.zeros((0, 2), dtype=np.int64)
NO_EDGES.setflags(write=False)


def _empty_f() -> F64:
    return np.zeros((0, 3), dtype=np.float64)


def _empty_i() -> I64:
    return np.zeros(0, dtype=np.int64)


@dataclass(frozen=True, eq=False)
class Mesh:
    """Vertices (N×3), polygons as `face_sizes` + flat `corners`, loose `edges`, a part per face."""

    vertices: F64 = field(default_factory=_empty_f)
    face_sizes: I64 = field(default_factory=_empty_i)
    corners: I64 = field(default_factory=_empty_i)
    edges: I64 = field(default_factory=lambda: NO_EDGES)  # edges not in a face
    face_part: I64 = field(default_factory=_empty_i)  # index into `parts`, one per face
    parts: tuple[str, ...] = ()
    # The Euler rotation (radians) curve_to_points stores on each point, Blender's named attribute
    # "rotation": None where no point has one (read as 0, as Named Attribute reads a missing one).
    point_rotation: F64 | None = None

    @property
    def faces(self) -> list[I64]:
        if not len(self.face_sizes):
            return []
        return np.split(self.corners, np.cumsum(self.face_sizes)[:-1])

    @property
    def face_parts(self) -> list[str]:
        """The PCG name of the part each face came from ("" where the part has no name)."""
        return [self.parts[i] if i >= 0 else "" for i in self.face_part]

    def with_vertices(self, vertices: F64) -> Mesh:
        return Mesh(
            vertices, self.face_sizes, self.corners, self.edges, self.face_part, self.parts, self.point_rotation
        )

    def labelled(self, part: str) -> Mesh:
        """Faces without a part get `part` (the innermost name wins, as in the source)."""
        if not len(self.face_part) or part == "":
            return self

        def make() -> tuple[I64, tuple[str, ...]] | None:
            unnamed = self.face_part < 0
            if not unnamed.any():
                return None
            parts = (*self.parts, part) if part not in self.parts else self.parts
            return np.where(unnamed, parts.index(part), self.face_part), parts

        labels = _LABELS.get((self.face_part,), (self.parts, part), make)
        if labels is None:
            return self
        return Mesh(self.vertices, self.face_sizes, self.corners, self.edges, labels[0], labels[1], self.point_rotation)

    def to_trimesh(self) -> object:
        from proc3d.optional import require

        trimesh = require("trimesh", "Mesh.to_trimesh")  # only here: trimesh is a heavy import

        tris = triangulate(self)
        return trimesh.Trimesh(vertices=self.vertices, faces=tris, process=False)


def triangulate(mesh: Mesh) -> I64:
    """Fan triangulation of each polygon (exact for the convex faces the primitives make), in face
    order: face f of n corners gives (f0, f1, f2), (f0, f2, f3), … Vectorised: a Python loop took
    seconds on the million faces a program may make."""
    sizes = mesh.face_sizes
    counts = np.maximum(sizes - 2, 0)
    total = int(counts.sum())
    if total == 0:
        return np.zeros((0, 3), dtype=np.int64)
    starts = np.cumsum(sizes) - sizes
    first = np.repeat(starts, counts)
    k = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts) + 1  # 1 … n-2 in each face
    c = mesh.corners
    out: I64 = np.stack([c[first], c[first + k], c[first + k + 1]], axis=1).astype(np.int64)
    return out


class NotEvaluableError(Exception):
    """A node the reference evaluator cannot compute (yet); carries the node name. Here, beside the
    data, so a kernel or an operation can raise it without importing the kernel table."""


@dataclass(frozen=True, eq=False)
class Spline:
    points: F64
    cyclic: bool
    part: str = ""  # the named line that made it, as a mesh face's part (the editor colours by it)
    # Per point, from set_curve_radius; None where it was never set (a sweep's profile is then at
    # scale 1, as in Blender). Nodes that make points from points carry it as Blender does.
    radius: F64 | None = None

    def moved(self, points: F64) -> Spline:
        """The same spline (its points' radii too) at new positions."""
        return Spline(points, self.cyclic, self.part, self.radius)

    def kept(self, keep: np.ndarray[Any, Any], cyclic: bool | None = None) -> Spline:
        """The points `keep` selects or indexes, with their radii."""
        radius = None if self.radius is None else self.radius[keep]
        return Spline(self.points[keep], self.cyclic if cyclic is None else cyclic, self.part, radius)


@dataclass(frozen=True, eq=False)
class Curves:
    splines: tuple[Spline, ...] = ()


@dataclass(frozen=True, eq=False)
class Instances:
    """Copies of one geometry, each with a 4×4 transform."""

    geometry: GeometrySet
    transforms: F64  # K×4×4


@dataclass(frozen=True, eq=False)
class GeometrySet:
    mesh: Mesh | None = None
    curves: Curves | None = None
    instances: tuple[Instances, ...] = ()

    @property
    def is_empty(self) -> bool:
        return self.mesh is None and self.curves is None and not self.instances


EMPTY = GeometrySet()


_LABELS = IdentityCache(16384)
_JOINS = IdentityCache(1024)


def join_meshes(meshes: Sequence[Mesh]) -> Mesh | None:
    meshes = [m for m in meshes if len(m.vertices) or len(m.face_sizes)]
    if not meshes:
        return None
    if len(meshes) == 1:
        return meshes[0]
    # The joined topology depends only on the inputs' topology: reuse it while that is unchanged.
    objects = tuple(a for m in meshes for a in (m.face_sizes, m.corners, m.edges, m.face_part))
    extra = tuple((m.parts, len(m.vertices)) for m in meshes)
    topo = _JOINS.get(objects, extra, lambda: _join_topology(meshes))
    rotation = None
    if any(m.point_rotation is not None for m in meshes):  # Blender's join fills a missing one with 0
        rotation = np.concatenate(
            [np.zeros_like(m.vertices) if m.point_rotation is None else m.point_rotation for m in meshes]
        )
    return Mesh(np.concatenate([m.vertices for m in meshes]), *topo, rotation)


def _join_topology(meshes: Sequence[Mesh]) -> tuple[I64, I64, I64, I64, tuple[str, ...]]:
    parts: list[str] = []
    sizes: list[I64] = []
    corners: list[I64] = []
    edges: list[I64] = []
    fparts: list[I64] = []
    offset = 0
    for m in meshes:
        for p in m.parts:
            if p not in parts:
                parts.append(p)
        remap = np.array([parts.index(p) for p in m.parts], dtype=np.int64)
        sizes.append(m.face_sizes)
        corners.append(m.corners + offset)
        edges.append(m.edges + offset)
        fparts.append(np.where(m.face_part >= 0, remap[np.maximum(m.face_part, 0)] if len(remap) else -1, -1))
        offset += len(m.vertices)
    return (
        np.concatenate(sizes),
        np.concatenate(corners),
        np.concatenate(edges),
        np.concatenate(fparts).astype(np.int64),
        tuple(parts),
    )
