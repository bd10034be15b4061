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
ORDER_FREE = {"extrude", "fill", "ico_sphere"}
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


def assert_same(prog: Program, ours: Mesh, theirs: dict[str, np.ndarray], where: str) -> None:
    tv = theirs["vertices"]
    if uses(prog, BY_VOLUME):
        np.testing.assert_allclose(ours.vertices.min(0), tv.min(0), atol=ATOL, err_msg=where)
        np.testing.assert_allclose(ours.vertices.max(0), tv.max(0), atol=ATOL, err_msg=where)
        mine = volume(ours.vertices, ours.face_sizes, ours.corners)
        blender = volume(tv, theirs["face_sizes"], theirs["corners"])
        assert mine == pytest.approx(blender, rel=VOLUME_RTOL), where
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
