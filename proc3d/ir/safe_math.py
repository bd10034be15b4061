"""Scalar and vector math with the semantics of Blender's Math and Vector Math nodes.

Blender's math is "safe": dividing by zero gives 0, the square root of a negative number gives 0, and
so on. Constant folding must agree with Blender, so the fold functions live here, not in `math`.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable

from proc3d import literals

Vec = tuple[float, float, float]


def divide(a: float, b: float) -> float:
    return a / b if b != 0 else 0.0


def power(a: float, b: float) -> float:
    if a < 0 and b != int(b):
        return 0.0
    if a == 0 and b < 0:
        return math.inf  # as Blender's powf; constant folding leaves non-finite results unfolded
    return float(a**b)


def sqrt(a: float) -> float:
    return math.sqrt(a) if a > 0 else 0.0


def log(a: float, base: float) -> float:
    if a <= 0 or base <= 0:
        return 0.0
    return divide(math.log(a), math.log(base))


def fmod(a: float, b: float) -> float:
    return math.fmod(a, b) if b != 0 else 0.0


def imod(a: int, b: int) -> int:
    return int(math.fmod(a, b)) if b != 0 else 0


def round_half_up(a: float) -> float:
    return float(math.floor(a + 0.5))


def sign(a: float) -> float:
    return float((a > 0) - (a < 0))


def asin(a: float) -> float:
    return math.asin(min(1.0, max(-1.0, a)))


def acos(a: float) -> float:
    return math.acos(min(1.0, max(-1.0, a)))


def fract(a: float) -> float:
    return a - math.floor(a)


def trunc(a: float) -> float:
    return float(math.trunc(a))


def clamp(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


def lerp(a: float, b: float, t: float) -> float:
    t = clamp(t, 0.0, 1.0)  # the Mix node clamps its factor
    return a + (b - a) * t


def map_range(x: float, from_min: float, from_max: float, to_min: float, to_max: float, clamp_: bool) -> float:
    factor = divide(x - from_min, from_max - from_min)
    out = to_min + factor * (to_max - to_min)
    if clamp_:
        out = clamp(out, min(to_min, to_max), max(to_min, to_max))
    return out


def float_to_int(a: float, mode: str) -> int:
    if not math.isfinite(a):
        return 0
    return {
        "round": lambda: math.floor(a + 0.5),
        "floor": lambda: math.floor(a),
        "ceil": lambda: math.ceil(a),
        "truncate": lambda: math.trunc(a),
    }[mode]()


def compare(a: float, b: float, op: str, epsilon: float) -> bool:
    return {
        "<": a < b,
        "<=": a <= b,
        ">": a > b,
        ">=": a >= b,
        "==": abs(a - b) <= epsilon,
        "!=": abs(a - b) > epsilon,
    }[op]


# ── vectors ─────────────────────────────────────────────────────────────────────────────────


def vmap(f: Callable[..., float], *vs: Vec) -> Vec:
    """A scalar function applied componentwise."""
    x, y, z = (f(*c) for c in zip(*vs, strict=True))
    return (x, y, z)


def dot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def length(a: Vec) -> float:
    return math.sqrt(dot(a, a))


def distance(a: Vec, b: Vec) -> float:
    return length((a[0] - b[0], a[1] - b[1], a[2] - b[2]))


def normalize(a: Vec) -> Vec:
    n = length(a)
    return (a[0] / n, a[1] / n, a[2] / n) if n != 0 else (0.0, 0.0, 0.0)


def scale(a: Vec, s: float) -> Vec:
    return (a[0] * s, a[1] * s, a[2] * s)


# ── float32, as Blender's sockets hold numbers ─────────────────────────────────────────────────

F32_MAX = 3.4028234663852886e38  # the largest finite float32: beyond it Blender holds inf
INT_MIN, INT_MAX = -(2**31), 2**31 - 1  # Blender's int sockets are 32-bit


def representable(v: object, kind: str) -> bool:
    """Does a socket of `kind` ("float", "int", "vector", "bool") hold `v` exactly as a finite value?

    Every value PCG computes must be: a literal, a parameter value and the result of each node. That
    is what keeps folding bounded (no unbounded integers) and NaN and inf out of every target."""
    if isinstance(v, bool):
        return kind == "bool"
    if isinstance(v, int):
        return INT_MIN <= v <= INT_MAX if kind == "int" else abs(v) <= F32_MAX
    if isinstance(v, float):
        return math.isfinite(v) and abs(v) <= F32_MAX
    if isinstance(v, tuple):
        for c in v:  # a loop, not all(): this runs for every vector of every live edit
            if not isinstance(c, int | float):
                return False
            c = float(c)
            if not (math.isfinite(c) and abs(c) <= F32_MAX):
                return False
        return True
    return False


def describe(v: object) -> str:
    """A value for a message: non-finite floats spelled out, big numbers short."""
    if isinstance(v, float) and not math.isfinite(v):
        return "NaN" if math.isnan(v) else ("infinity" if v > 0 else "minus infinity")
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) > 10**12:
        return f"{v:.3e}".replace("e+", "e")
    if isinstance(v, tuple):
        return "(" + ", ".join(describe(c) for c in v) + ")"
    return literals.message(v)


_F32 = struct.Struct("f")
_F32X3 = struct.Struct("fff")


def f32(v: float) -> float:
    """`v` rounded to float32 (beyond its range: ±inf, as Blender would hold)."""
    try:
        return float(_F32.unpack(_F32.pack(v))[0])
    except OverflowError:
        return math.copysign(math.inf, v)


def f32x3(v: Vec) -> Vec:
    try:
        x, y, z = _F32X3.unpack(_F32X3.pack(*v))
    except OverflowError:
        x, y, z = (f32(c) for c in v)
    return (x, y, z)


def as_socket(v: object, kind: str) -> object:
    """A value as a Blender socket of `kind` ("float", "vector", …) holds it: floats in float32.

    Blender computes math nodes in float32; rounding every operand and result the same way makes
    folding and the reference evaluator agree with it where it matters, such as ceil(2.7 / 0.18),
    which is 16 in float64 but 15 in Blender."""
    if kind == "float" and isinstance(v, int | float) and not isinstance(v, bool):
        return f32(float(v))
    if kind == "vector" and isinstance(v, tuple):
        return f32x3(v)
    return v


def align_euler(rotation: Vec, factor: float, vector: Vec, axis: str) -> Vec:
    """Blender's Align Euler to Vector, pivot Auto (node_fn_align_euler_to_vector.cc): the rotation
    turned, by `factor` of the way, so that its local `axis` points along `vector`; Euler XYZ radians
    in and out (mat3_to_eul's choice of the smaller of its two solutions)."""
    if vector == (0.0, 0.0, 0.0):
        return rotation
    old = _euler_rows(rotation)
    local = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}[axis]
    old_axis = tuple(sum(old[r][c] * local[c] for c in range(3)) for r in range(3))
    new_axis = normalize(vector)
    k = cross(old_axis, new_axis)  # type: ignore[arg-type]
    if k == (0.0, 0.0, 0.0):  # parallel: any axis normal to the old one
        k = cross(old_axis, (1.0, 0.0, 0.0))  # type: ignore[arg-type]
        if k == (0.0, 0.0, 0.0):
            k = cross(old_axis, (0.0, 1.0, 0.0))  # type: ignore[arg-type]
    d = dot(old_axis, new_axis)  # type: ignore[arg-type]
    if d >= 0:  # angle_normalized_v3v3: the half-chord form keeps small angles exact
        full = 2.0 * math.asin(min(1.0, distance(old_axis, new_axis) / 2.0))  # type: ignore[arg-type]
    else:
        opposite = (-old_axis[0] - new_axis[0], -old_axis[1] - new_axis[1], -old_axis[2] - new_axis[2])
        full = math.pi - 2.0 * math.asin(min(1.0, length(opposite) / 2.0))
    turn = _axis_angle_rows(normalize(k), factor * full)
    m = [[sum(turn[r][i] * old[i][c] for i in range(3)) for c in range(3)] for r in range(3)]
    return _euler_of(m)


def _euler_rows(r: Vec) -> list[list[float]]:
    cx, cy, cz = (math.cos(a) for a in r)
    sx, sy, sz = (math.sin(a) for a in r)
    return [
        [cy * cz, sx * sy * cz - cx * sz, cx * sy * cz + sx * sz],
        [cy * sz, sx * sy * sz + cx * cz, cx * sy * sz - sx * cz],
        [-sy, sx * cy, cx * cy],
    ]


def _axis_angle_rows(k: Vec, angle: float) -> list[list[float]]:
    x, y, z = k
    c, s = math.cos(angle), math.sin(angle)
    t = 1.0 - c
    return [
        [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
        [x * y * t + z * s, c + y * y * t, y * z * t - x * s],
        [x * z * t - y * s, y * z * t + x * s, c + z * z * t],
    ]


def _euler_of(m: list[list[float]]) -> Vec:
    """mat3_normalized_to_eul: of its two solutions, the one with the smaller sum of magnitudes."""
    cy = math.hypot(m[0][0], m[1][0])
    if cy > 16.0 * 1.1920929e-07:
        e1 = (math.atan2(m[2][1], m[2][2]), math.atan2(-m[2][0], cy), math.atan2(m[1][0], m[0][0]))
        e2 = (math.atan2(-m[2][1], -m[2][2]), math.atan2(-m[2][0], -cy), math.atan2(-m[1][0], -m[0][0]))
    else:
        e1 = e2 = (math.atan2(-m[1][2], m[1][1]), math.atan2(-m[2][0], cy), 0.0)
    return e2 if sum(abs(a) for a in e1) > sum(abs(a) for a in e2) else e1
