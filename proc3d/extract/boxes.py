"""Oriented boxes: read from StructureNet, fitted to part vertices by PCA, and written as a
chain of PCG transforms that reproduces their eight corners exactly.

A box is its centre and a 3×3 matrix whose columns are its full edge vectors; its corners are
centre + A · (±½, ±½, ±½). Data boxes are not always exactly rectangular (StructureNet's dir2 is
not forced orthogonal to dir1), so a box is written through the singular value decomposition
A = U Σ Vᵀ: a unit cube turned by Vᵀ, scaled by Σ, turned by U and moved to the centre, which is
the box itself even when it is sheared. A rectangular box needs only `cube(size) |> R |> T`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

F64 = np.ndarray[Any, np.dtype[np.float64]]
SIGNS = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])


@dataclass(frozen=True)
class Box:
    center: F64
    axes: F64  # columns: the full edge vectors

    def corners(self) -> F64:
        out: F64 = self.center + SIGNS @ self.axes.T
        return out

    def transformed(self, m: F64) -> Box:
        return Box(m @ self.center, m @ self.axes)

    @property
    def extent(self) -> float:
        return float(np.linalg.norm(self.axes, axis=0).max())


def from_structurenet(b: list[float]) -> Box:
    center = np.array(b[0:3])
    lengths = np.array(b[3:6])
    d1, d2 = np.array(b[6:9]), np.array(b[9:12])
    d1 = d1 / max(float(np.linalg.norm(d1)), 1e-30)
    d2 = d2 / max(float(np.linalg.norm(d2)), 1e-30)
    d3 = np.cross(d1, d2)
    d3 = d3 / max(float(np.linalg.norm(d3)), 1e-30)
    return Box(center, np.stack([d1 * lengths[0], d2 * lengths[1], d3 * lengths[2]], axis=1))


LARGEST = 1e6  # metres: a box number beyond this is a unit error, not a shape
SQUARE_COS = 0.05  # dir1 and dir2 further than this from square (about 3°) make a box degenerate


def degenerate(b: list[float]) -> str:
    """Why a StructureNet box cannot be read ("" when it can): a number that is not finite, a
    negative edge length, a zero direction, or directions not square to each other. A zero edge
    length is not degenerate: the loader thickens it, with a note."""
    if not all(math.isfinite(x) for x in b):
        return "a number that is not finite (NaN or infinity)"
    if max(abs(x) for x in b) > LARGEST:
        return f"a number beyond ±{LARGEST:g} (shapes are in metres)"
    if min(b[3:6]) < 0:
        return f"a negative edge length ({', '.join(num(x) for x in b[3:6])})"
    d1, d2 = np.array(b[6:9]), np.array(b[9:12])
    n1, n2 = float(np.linalg.norm(d1)), float(np.linalg.norm(d2))
    if n1 < 1e-9 or n2 < 1e-9:
        return "a zero direction vector"
    cos = abs(float(d1 @ d2)) / (n1 * n2)
    if cos > SQUARE_COS:
        return f"dir1 and dir2 are {math.degrees(math.acos(min(cos, 1.0))):.1f}° apart, not square"
    return ""


FLAT = 1e-6  # an extent below this (relative to the part's largest) makes the part flat


def fit(points: F64) -> tuple[Box, str]:
    """The PCA box of a part's vertices: the centroid (the box is then centred on the middle of the
    extents), the principal axes, the extents along them. A part with too few vertices, or a flat
    one, gets a fallback (the axis-aligned box, thickened) and a note saying so."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 4:
        if not len(pts):
            return Box(np.zeros(3), np.eye(3) * 1e-3), "no vertices: a 1 mm box at the origin"
        lo, hi = pts.min(0), pts.max(0)
        size = np.maximum(hi - lo, 1e-3)
        return Box((lo + hi) / 2, np.diag(size)), f"{len(pts)} vertices, too few for PCA: an axis-aligned box"
    centroid = pts.mean(0)
    _, _, vt = np.linalg.svd(pts - centroid, full_matrices=False)
    axes = vt.T
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    local = (pts - centroid) @ axes
    lo, hi = local.min(0), local.max(0)
    size = hi - lo
    note = ""
    if size.min() < FLAT * max(size.max(), 1e-30):
        note = "flat: thickened to 1 mm"
        size = np.maximum(size, 1e-3)
    center = centroid + axes @ ((lo + hi) / 2)
    return Box(center, axes * size), note


def euler_xyz(r: F64) -> tuple[float, float, float]:
    """Blender's Euler XYZ angles (radians) of a rotation matrix: R = Rz · Ry · Rx."""
    sy = -float(r[2, 0])
    ry = math.asin(max(-1.0, min(1.0, sy)))
    if math.cos(ry) > 1e-9:
        rx = math.atan2(float(r[2, 1]), float(r[2, 2]))
        rz = math.atan2(float(r[1, 0]), float(r[0, 0]))
    else:  # gimbal lock: put all of the turn about X
        rz = 0.0
        rx = math.atan2(-float(r[1, 2]), float(r[1, 1]))
    return rx, ry, rz


def num(x: float) -> str:
    # 7 significant digits keep every corner within 1e-6 of its box for shapes of metres.
    s = f"{x:.7g}" if abs(x) >= 1e-12 else "0"
    return "0" if s in ("-0", "0") else s


def vec(v: Any) -> str:
    return "(" + ", ".join(num(float(c)) for c in v) + ")"


def _rotation(r: F64) -> str | None:
    angles = [math.degrees(a) for a in euler_xyz(r)]
    if all(abs(a) < 1e-9 for a in angles):
        return None
    return vec(angles)


def pcg(box: Box) -> str:
    """A PCG expression for the box (a cube of size 1 transformed, or a sized cube turned)."""
    lengths = np.linalg.norm(box.axes, axis=0)
    dirs = box.axes / np.where(lengths > 0, lengths, 1.0)
    rectangular = np.allclose(dirs.T @ dirs, np.eye(3), atol=1e-12) and np.linalg.det(dirs) > 0
    if not rectangular:  # nearly rectangular (StructureNet's dir2 is not quite square to dir1): the
        # nearest rectangular box, when its corners are within 1e-7 of the box's
        nearest = nearest_rotation(dirs)
        near = Box(box.center, nearest * lengths)
        if float(np.abs(near.corners() - box.corners()).max()) <= 1e-7:
            dirs, rectangular = nearest, True
    if rectangular:
        expr = f"cube(size={vec(lengths)})"
        rot = _rotation(dirs)
        if rot:
            expr += f" |> R{rot}"
        return expr + _move(box.center)
    u, s, vt = np.linalg.svd(box.axes)
    if np.linalg.det(u) < 0:
        u[:, 2], s[2] = -u[:, 2], -s[2]
    if np.linalg.det(vt) < 0:
        vt[2, :], s[2] = -vt[2, :], -s[2]
    expr = "cube(size=1)"
    rot = _rotation(vt)
    if rot:
        expr += f" |> R{rot}"
    expr += f" |> S{vec(s)}"
    rot = _rotation(u)
    if rot:
        expr += f" |> R{rot}"
    return expr + _move(box.center)


def nearest_rotation(dirs: F64) -> F64:
    """The rotation nearest a box's unit edge directions (data boxes can be slightly sheared, or
    left-handed: a box is the same box with an edge reversed)."""
    u, _, vt = np.linalg.svd(dirs)
    rot: F64 = u @ vt
    if np.linalg.det(rot) < 0:
        rot[:, 2] = -rot[:, 2]
    return rot


def _move(center: F64) -> str:
    t = vec(center)
    return "" if t == "(0, 0, 0)" else f" |> T{t}"
