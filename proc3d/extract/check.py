"""What an extracted program builds, measured against its input: the boxes it makes (read back from
the reference evaluator's mesh), how far they are from the input's boxes, and which of them touch.

The tests, `tools/extract_report.py` and docs/extract.md use these; extraction itself does not
(it places parts by construction), so they check it independently.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from proc3d.extract.boxes import F64

Corners = F64  # 8 × 3


def mesh_boxes(vertices: F64, faces: Sequence[Sequence[int]] | Sequence[Any]) -> list[Corners]:
    """The boxes of a mesh made of cubes: its connected pieces of 8 vertices each."""
    parent = list(range(len(vertices)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for face in faces:
        f = [int(x) for x in face]
        for a, b in itertools.pairwise(f):
            ra, rb = find(a), find(b)
            if ra != rb:
                parent[ra] = rb
    groups: dict[int, list[int]] = {}
    for i in range(len(vertices)):
        groups.setdefault(find(i), []).append(i)
    return [np.asarray(vertices)[idx] for idx in groups.values()]


def separation(a: Corners, b: Corners) -> float:
    """The signed separation of two boxes given by their corners (box_separation)."""
    ea, eb = np.stack(_edges(a), axis=1), np.stack(_edges(b), axis=1)
    return box_separation(a.mean(0), ea, b.mean(0), eb)


def box_separation(ca: F64, ea: F64, cb: F64, eb: F64, stop: float = math.inf) -> float:
    """The separating-axis gap between two boxes (parallelepipeds: a centre and the full edge
    vectors as columns): positive when they are apart (a lower bound on their distance), 0 when
    they touch, negative when they overlap (by at least that much along every axis tried). Returns
    early, with a gap above `stop`, when the world axes already separate them by more than that."""
    d = cb - ca
    world = float((np.abs(d) - 0.5 * (np.abs(ea).sum(axis=1) + np.abs(eb).sum(axis=1))).max())
    if world > stop:
        return world
    faces = [np.cross(e[:, [1, 2, 0]].T, e[:, [2, 0, 1]].T) for e in (ea, eb)]
    crossed = np.cross(ea.T[:, None, :], eb.T[None, :, :]).reshape(9, 3)
    axes = np.concatenate([*faces, crossed])
    norms = np.linalg.norm(axes, axis=1)
    axes = axes[norms > 1e-9] / norms[norms > 1e-9, None]
    gap = np.abs(axes @ d) - 0.5 * np.abs(axes @ ea).sum(axis=1) - 0.5 * np.abs(axes @ eb).sum(axis=1)
    return max(world, float(gap.max()))


def _edges(c: Corners) -> list[F64]:
    """Three edge vectors of a box from its corners: to the nearest corner, to the nearest one
    square to that, and to the one that completes them (a face diagonal can be nearer than a
    long edge)."""
    d = c[1:] - c[0]
    order = np.argsort(np.linalg.norm(d, axis=1))
    e1 = d[order[0]]

    def square(*es: F64) -> Callable[[int], bool]:
        return lambda i: all(abs(float(d[i] @ e)) <= 1e-6 * float(np.linalg.norm(d[i]) * np.linalg.norm(e)) for e in es)

    e2 = d[next((i for i in order[1:] if square(e1)(i)), order[1])]
    e3 = d[next((i for i in order[1:] if square(e1, e2)(i)), order[2])]
    return [e1, e2, e3]


def contacts(bs: list[Corners], tol: float = 1e-6) -> dict[tuple[int, int], float]:
    """Every pair of boxes that touch or overlap (separation at most `tol`), with its separation."""
    out = {}
    for i, j in itertools.combinations(range(len(bs)), 2):
        s = separation(bs[i], bs[j])
        if s <= tol:
            out[(i, j)] = s
    return out


def deviation(expected: list[Corners], built: list[Corners]) -> float:
    """How far the built boxes are from the expected ones: boxes are paired smallest distance
    first, the distance of a pair being the largest from a corner of one to the nearest corner of
    the other, either way; the largest over the pairs. Infinite when the counts differ."""
    if len(expected) != len(built):
        return float("inf")
    if not expected:
        return 0.0
    e, b = np.array(expected), np.array(built)  # n × 8 × 3
    d = np.linalg.norm(e[:, None, :, None] - b[None, :, None, :], axis=4)  # n × n × 8 × 8
    pair = np.maximum(d.min(axis=3).max(axis=2), d.min(axis=2).max(axis=2))
    worst = 0.0
    for _ in range(len(expected)):
        i, j = np.unravel_index(int(np.argmin(pair)), pair.shape)
        worst = max(worst, float(pair[i, j]))
        pair[i, :] = np.inf
        pair[:, j] = np.inf
    return worst


def built_boxes(program: object, values: dict[str, object] | None = None) -> list[Corners]:
    from proc3d.geometry.evaluate import evaluate

    mesh = evaluate(program, values or {})  # type: ignore[arg-type]
    return mesh_boxes(mesh.vertices, mesh.faces)


def attachment_failures(program: object, fractions: tuple[float, ...] = (0.0, 1.0), tol: float = 1e-6) -> list[str]:
    """Each float parameter set to points of its range (0 its minimum, 1 its maximum), one at a
    time: the pairs of boxes that touched at the defaults and no longer do (floating), or overlap
    deeper (sunk), each as a line saying which. A lean (a parameter named `*_tilt`) turns a part
    about the edge it stands on, which cannot keep a contact along its face (an arm against a
    back): there, each box must still touch one box it touched, and none may sink."""
    base = built_boxes(program)
    touching = contacts(base, tol)
    out = []
    for p in program.params:  # type: ignore[attr-defined]
        if p.type.name != "float" or p.min is None or p.max is None:
            continue
        for t in fractions:
            value = p.min + t * (p.max - p.min)
            moved = built_boxes(program, {p.name: value})
            if len(moved) != len(base):
                out.append(f"{p.name} = {value:g}: {len(moved)} boxes, not {len(base)}")
                continue
            held: dict[int, bool] = {}
            for (i, j), s0 in touching.items():
                s = separation(moved[i], moved[j])
                for k in (i, j):
                    held[k] = held.get(k, False) or s <= tol
                if s > tol and not p.name.endswith("_tilt"):
                    out.append(f"{p.name} = {value:g}: boxes {i} and {j} float {s:.3g} apart")
                elif s < s0 - tol:
                    out.append(f"{p.name} = {value:g}: boxes {i} and {j} sink {s0 - s:.3g} deeper")
            out += [
                f"{p.name} = {value:g}: box {k} floats: it touches none of its contacts"
                for k, h in held.items()
                if not h
            ]
    return out
