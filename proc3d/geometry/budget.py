"""The evaluator's budget: vertices and faces, for every node's output, counted before allocation.

The evaluator keeps every node's last value (that is what makes a live edit recompute only what
changed), so what a program costs in memory is the sum of its nodes' outputs, not its largest one:
twelve grids each under a per-node limit, joined, once took 7.8 GB. Each geometry node therefore
states, from its arguments alone, how many vertices (curve points and instances count as vertices)
and faces it is about to make (each kernel's `size`, `proc3d.geometry.kernels`); the budget adds
them up over the program, replacing a node's old claim when it is recomputed, and refuses (PCG400)
before the kernel runs.

The default budget keeps the evaluator and every mesh target under 2 GB of memory on any program it
admits, with the largest one under 2 seconds (docs/benchmarks.md, "Budgets", has the figures).
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable
from dataclasses import dataclass

from proc3d.geometry.data import GeometrySet

DEFAULT_VERTEX_LIMIT = 250_000
DEFAULT_FACE_LIMIT = 250_000


@dataclass(frozen=True)
class Size:
    vertices: int = 0  # mesh vertices, curve points and instance transforms
    faces: int = 0
    corners: int = 0  # face corners: what a node that walks faces (extrude) grows with

    def __add__(self, other: Size) -> Size:
        return Size(self.vertices + other.vertices, self.faces + other.faces, self.corners + other.corners)

    def times(self, k: int) -> Size:
        return Size(self.vertices * k, self.faces * k, self.corners * k)


NOTHING = Size()


def shallow(geo: GeometrySet) -> Size:
    """What a value holds itself: its mesh and curves, and one transform per instance."""
    return Size(*counts(geo))


def joined(geos: Iterable[GeometrySet]) -> Size:
    """What a join of `geos` holds."""
    vertices = faces = corners = 0
    for geo in geos:
        v, f, c = counts(geo)
        vertices, faces, corners = vertices + v, faces + f, corners + c
    return Size(vertices, faces, corners)


def counts(geo: GeometrySet) -> tuple[int, int, int]:
    """shallow() as plain ints: this runs for every node of every live edit."""
    vertices = faces = corners = 0
    m = geo.mesh
    if m is not None:
        vertices, faces, corners = len(m.vertices), len(m.face_sizes), len(m.corners)
    if geo.curves is not None:
        vertices += sum(len(s.points) for s in geo.curves.splines)
    if geo.instances:
        vertices += sum(len(i.transforms) for i in geo.instances)
    return vertices, faces, corners


def realized(geo: GeometrySet) -> Size:
    """What the value becomes once every instance is made real (arrays are not touched)."""
    out = shallow(geo) + Size(-sum(len(i.transforms) for i in geo.instances))
    for inst in geo.instances:
        out += realized(inst.geometry).times(len(inst.transforms))
    return out


def curve_points(geo: GeometrySet) -> list[int]:
    return [len(s.points) for s in geo.curves.splines] if geo.curves is not None else []


class Budget:
    """The vertices and faces held by every node's current value, against the limits."""

    def __init__(self, vertex_limit: int = DEFAULT_VERTEX_LIMIT, face_limit: int = DEFAULT_FACE_LIMIT) -> None:
        self.vertex_limit = vertex_limit
        self.face_limit = face_limit
        self.claims: dict[Hashable, Size] = {}
        self.vertices = 0
        self.faces = 0

    def claim(self, who: Hashable, size: Size) -> str | None:
        """Record `who`'s new value; or, if it does not fit, say why and change nothing."""
        old = self.claims.get(who, NOTHING)
        vertices = self.vertices - old.vertices + size.vertices
        faces = self.faces - old.faces + size.faces
        if size.vertices > self.vertex_limit:
            return f"would make {size.vertices:,} vertices, over the limit of {self.vertex_limit:,}"
        if size.faces > self.face_limit:
            return f"would make {size.faces:,} faces, over the limit of {self.face_limit:,}"
        if vertices > self.vertex_limit:
            return (
                f"would bring the program's nodes to {vertices:,} vertices in all, "
                f"over the limit of {self.vertex_limit:,}"
            )
        if faces > self.face_limit:
            return f"would bring the program's nodes to {faces:,} faces in all, over the limit of {self.face_limit:,}"
        self.claims[who] = size
        self.vertices, self.faces = vertices, faces
        return None
