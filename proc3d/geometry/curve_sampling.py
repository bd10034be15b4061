"""Curves sampled along their length: Resample Curve (count mode) and Trim Curve (factor mode).

Both follow Blender's poly-curve code (geometry/intern/resample_curves.cc, trim_curves.cc and
BLI_length_parameterize.hh): a spline's length is the sum of its segments (with the closing one
when it is cyclic), and a point at a length lies on the segment whose end is the first one past
it; at or past the total length it is the end of the last segment.
"""

from __future__ import annotations

import numpy as np

from proc3d.geometry.data import F64, Curves, GeometrySet, Mesh, Spline
from proc3d.geometry.operations import euler_of_axes, frames


def _segments(s: Spline) -> tuple[F64, F64]:
    """Each segment's end point and the accumulated length at it (Blender's `lengths`)."""
    p = s.points
    ends = np.concatenate([p[1:], p[:1]]) if s.cyclic else p[1:]
    starts = p[: len(ends)]
    return ends, np.cumsum(np.linalg.norm(ends - starts, axis=1))


def _values(s: Spline) -> F64:
    """The point values sampled along a spline: its positions, and its radii when set (Blender
    interpolates every point attribute at the same segment and factor)."""
    return s.points if s.radius is None else np.column_stack([s.points, s.radius])


def _spline(s: Spline, values: F64, cyclic: bool) -> Spline:
    radius = None if s.radius is None else np.ascontiguousarray(values[:, 3])
    return Spline(np.ascontiguousarray(values[:, :3]), cyclic, s.part, radius)


def _at(s: Spline, ends: F64, lengths: F64, at: F64) -> F64:
    """The point values (`_values`) at the lengths `at` along the spline (Blender's sample_at_length)."""
    return _sample(_values(s), s.cyclic, lengths, at)


def _sample(values: F64, cyclic: bool, lengths: F64, at: F64) -> F64:
    """Per-point values (one row per control point) at the lengths `at` along the spline."""
    seg = np.searchsorted(lengths, at, side="right")  # upper_bound: the segment whose end is past
    past = at >= lengths[-1]
    seg = np.where(past, len(lengths) - 1, seg)
    start_len = np.where(seg > 0, lengths[np.maximum(seg - 1, 0)], 0.0)
    seg_len = lengths[seg] - start_len
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = np.where(seg_len > 0, (at - start_len) / np.where(seg_len > 0, seg_len, 1.0), 0.0)
    factor = np.where(past, 1.0, factor)[:, None]
    value_ends = np.concatenate([values[1:], values[:1]]) if cyclic else values[1:]
    a, b = values[seg], value_ends[seg]
    out: F64 = a + (b - a) * factor
    return out


def resample(geo: GeometrySet, count: int) -> GeometrySet:
    """Every spline as `count` points at equal lengths: an open one from its start to its end, a
    closed one around its whole loop (and still closed)."""
    if geo.curves is None:
        return geo
    count = max(count, 1)
    splines = tuple(_resample(s, count) for s in geo.curves.splines)
    return GeometrySet(geo.mesh, Curves(splines), geo.instances)


def _resample(s: Spline, count: int) -> Spline:
    if len(s.points) < 2 or count == 1:  # Blender: one point, the first
        return s.kept(np.zeros(count, dtype=np.int64))
    ends, lengths = _segments(s)
    return _spline(s, _at(s, ends, lengths, _even(s, lengths, count)), s.cyclic)


def _even(s: Spline, lengths: F64, count: int) -> F64:
    """The lengths of `count` points evenly spaced along a spline: the ends kept on an open one."""
    total = float(lengths[-1])
    step = total / (count - (0 if s.cyclic else 1))
    out: F64 = np.minimum(total, np.arange(count) * step)
    return out


def to_points(geo: GeometrySet, count: int) -> GeometrySet:
    """Curve to Points, count mode: each spline's points as `resample` places them, as mesh vertices
    (Blender's point cloud through Points to Vertices), each with the rotation Blender stores there:
    the curve's tangent and normal interpolated as the positions are and normalized
    (resample_curves.cc), made the Z and X axes of a rotation (node_geo_curve_to_points.cc)."""
    if geo.curves is None or not geo.curves.splines:
        return GeometrySet()
    count = max(count, 1)
    points, rotations = [], []
    for s in geo.curves.splines:
        tangents, normals = frames(s)
        columns = np.column_stack([s.points, tangents, normals])
        if len(s.points) < 2 or count == 1:  # one point, the first, as resample
            sampled = columns[np.zeros(count, dtype=np.int64)]
        else:
            lengths = _segments(s)[1]
            sampled = _sample(columns, s.cyclic, lengths, _even(s, lengths, count))
        points.append(sampled[:, :3])
        rotations.append(euler_of_axes(_unit(sampled[:, 6:9]), _unit(sampled[:, 3:6])))
    return GeometrySet(Mesh(np.concatenate(points), point_rotation=np.concatenate(rotations)))


def _unit(v: F64) -> F64:
    out: F64 = v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-30)
    return out


def trim(geo: GeometrySet, start: float, end: float) -> GeometrySet:
    """Every spline cut to the part between the factors `start` and `end` of its length, opened."""
    if geo.curves is None:
        return geo
    splines = tuple(_trim(s, start, end) for s in geo.curves.splines)
    return GeometrySet(geo.mesh, Curves(splines), geo.instances)


def _trim(s: Spline, start: float, end: float) -> Spline:
    if len(s.points) < 2:
        return s.kept(np.arange(len(s.points)), cyclic=False)
    ends, lengths = _segments(s)
    total = float(lengths[-1])

    def length_of(factor: float) -> float:  # Blender clamps the length, not the factor
        return min(max(factor * total, 0.0), total)

    a = length_of(start)
    if s.cyclic:
        b = length_of(end)
        same = (0.0 if a == total else a) == (0.0 if b == total else b)
    else:
        b = a if end <= start else length_of(end)  # the raw factors are compared
        same = a == b
    if same and b <= a:  # one point
        return _spline(s, _at(s, ends, lengths, np.array([a])), False)
    if b < a:  # a closed spline, cut across its first point: go on round the loop
        b += total
    # The control points strictly inside (a, b), going round a closed spline a second time.
    marks = np.concatenate([[0.0], lengths[:-1] if s.cyclic else lengths])  # where each point is
    index = np.arange(len(s.points))
    if s.cyclic:
        marks, index = np.concatenate([marks, marks + total, [2 * total]]), np.concatenate([index, index, [0]])
    inside = index[(marks > a) & (marks < b)]
    ends_at = _at(s, ends, lengths, np.array([a, b if b <= total else b - total]))
    values = np.concatenate([ends_at[:1], _values(s)[inside], ends_at[1:]])
    return _spline(s, values, False)
