"""Blender's Random Value node, bit for bit: the lookup3 hash and the four data types.

Transcribed from Blender's source: `noise::hash` and `noise::hash_to_float` (blenlib/intern/noise.cc,
Bob Jenkins' lookup3 final mix) and the multi-functions of nodes/function/nodes/node_fn_random_value.cc.
All arithmetic is Blender's: uint32 with wraparound for the hash, float32 for every float step. An id
or seed is a C `int` that Blender passes as `uint32_t`, so a negative one hashes as its two's
complement. Tested against the real bpy 5.0 and 4.2 by tests/test_blender_hash.py.

Two forms of each function: a scalar one (Python ints and floats; a float result equals the float32
Blender computes) and a vectorised one over numpy arrays (suffix `_array`; the arguments broadcast).
numpy is imported inside the array functions: `pcgc --help` imports no numpy.

Note the argument order: float and vector hash (seed, id), int and bool hash (id, seed). Float,
vector and bool are the same in 4.2 and 5.0; the integer formula changed (see `random_int`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from proc3d.ir.safe_math import f32

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt

    ArrayLike = npt.ArrayLike
    U32 = npt.NDArray[np.uint32]
    F32 = npt.NDArray[np.float32]

_MASK = 0xFFFFFFFF
_SEED = 0xDEADBEEF + 13  # lookup3's initial value, before `+ (length << 2)`
_TWO_32 = 4294967296.0  # float(0xFFFFFFFFu) in float32: 2^32, rounded up


def _rot(x: int, k: int) -> int:
    return ((x << k) | (x >> (32 - k))) & _MASK


def _final(a: int, b: int, c: int) -> int:
    """lookup3's `final(a, b, c)`; Blender returns only c."""
    c = ((c ^ b) - _rot(b, 14)) & _MASK
    a = ((a ^ c) - _rot(c, 11)) & _MASK
    b = ((b ^ a) - _rot(a, 25)) & _MASK
    c = ((c ^ b) - _rot(b, 16)) & _MASK
    a = ((a ^ c) - _rot(c, 4)) & _MASK
    b = ((b ^ a) - _rot(a, 14)) & _MASK
    c = ((c ^ b) - _rot(b, 24)) & _MASK
    return c


def hash_uint(*keys: int) -> int:
    """`noise::hash(kx)`, `hash(kx, ky)` or `hash(kx, ky, kz)`: a uint32. Keys are taken mod 2^32,
    as C converts an `int` to `uint32_t`."""
    if not 1 <= len(keys) <= 3:
        raise ValueError("Blender's hash takes one to three keys")
    a = b = c = (_SEED + (len(keys) << 2)) & _MASK
    a = (a + keys[0]) & _MASK
    if len(keys) > 1:
        b = (b + keys[1]) & _MASK
    if len(keys) > 2:
        c = (c + keys[2]) & _MASK
    return _final(a, b, c)


def hash_to_float(*keys: int) -> float:
    """`noise::hash_to_float`: float(hash) / float(0xFFFFFFFF) in float32, in [0, 1] (1 included:
    the hash rounds to float32 first)."""
    return f32(float(hash_uint(*keys))) / _TWO_32  # a power of two: the division is exact


def _int32(v: int) -> int:
    v &= _MASK
    return v - (1 << 32) if v & 0x80000000 else v


def random_float(min_value: float, max_value: float, id: int, seed: int) -> float:
    """Random Value, Float: `hash_to_float(seed, id) * (max - min) + min`. min > max just flips."""
    lo, hi = f32(min_value), f32(max_value)
    return f32(f32(hash_to_float(seed, id) * f32(hi - lo)) + lo)


def random_vector(
    min_value: tuple[float, float, float], max_value: tuple[float, float, float], id: int, seed: int
) -> tuple[float, float, float]:
    """Random Value, Vector: component k is `hash_to_float(seed, id, k)`, scaled like a float."""
    x, y, z = (
        f32(f32(hash_to_float(seed, id, k) * f32(f32(hi) - f32(lo))) + f32(lo))
        for k, (lo, hi) in enumerate(zip(min_value, max_value, strict=True))
    )
    return (x, y, z)


def random_int(min_value: int, max_value: int, id: int, seed: int, *, blender: tuple[int, int] = (5, 0)) -> int:
    """Random Value, Integer, in [min, max] (either order). Blender 5.0 and 4.2 differ (measured):

    - 5.0: min and max swapped if reversed, then `min + hash(id, seed) % (max - min + 1)`, in C's
      int/uint32 arithmetic. A span of the whole int32 range (a count of 2^32, 0 in C) would trap in
      Blender (division by zero); here it is taken as 2^32, so the hash itself is added.
    - 4.2: `floor(hash_to_float(id, seed) * (max + 1 - min) + min)`, the count C int arithmetic and
      each product and sum float32; reversed bounds give values in (max, min] (floor of the flipped
      interval).
    """
    if blender < (5, 0):
        span = f32(float(_int32(max_value + 1 - min_value)))
        value = f32(f32(hash_to_float(id, seed) * span) + f32(float(_int32(min_value))))
        return _float_to_int32(math.floor(value) if math.isfinite(value) else value)
    lo, hi = sorted((_int32(min_value), _int32(max_value)))
    count = (hi - lo + 1) & _MASK
    offset = hash_uint(id, seed) % count if count else hash_uint(id, seed)
    return _int32(lo + offset)


def random_bool(probability: float, id: int, seed: int) -> bool:
    """Random Value, Boolean: `hash_to_float(id, seed) <= probability`."""
    return hash_to_float(id, seed) <= f32(probability)


def _float_to_int32(v: float) -> int:
    """C's float-to-int conversion as x86 does it: out of range (or NaN) gives INT_MIN."""
    if math.isnan(v) or not -2147483648.0 <= v < 2147483648.0:
        return -2147483648
    return int(v)


# ---- numpy --------------------------------------------------------------------------------------


def _u32(v: ArrayLike) -> U32:
    import numpy as np

    a = np.asarray(v)
    if a.dtype.kind == "f":
        raise TypeError("ids and seeds are integers")
    return (a.astype(np.int64) & _MASK).astype(np.uint32)


def _rot_array(x: U32, k: int) -> U32:
    import numpy as np

    rotated: U32 = (x << np.uint32(k)) | (x >> np.uint32(32 - k))
    return rotated


def hash_uint_array(*keys: ArrayLike) -> U32:
    """`hash_uint` over arrays (broadcast); uint32 wraps as in C."""
    import numpy as np

    if not 1 <= len(keys) <= 3:
        raise ValueError("Blender's hash takes one to three keys")
    ks = np.broadcast_arrays(*(_u32(k) for k in keys))
    init = np.uint32((_SEED + (len(keys) << 2)) & _MASK)
    with np.errstate(over="ignore"):
        a = np.full(ks[0].shape, init, dtype=np.uint32) + ks[0]
        b = np.full(ks[0].shape, init, dtype=np.uint32) + (ks[1] if len(ks) > 1 else np.uint32(0))
        c = np.full(ks[0].shape, init, dtype=np.uint32) + (ks[2] if len(ks) > 2 else np.uint32(0))
        c = (c ^ b) - _rot_array(b, 14)
        a = (a ^ c) - _rot_array(c, 11)
        b = (b ^ a) - _rot_array(a, 25)
        c = (c ^ b) - _rot_array(b, 16)
        a = (a ^ c) - _rot_array(c, 4)
        b = (b ^ a) - _rot_array(a, 14)
        c = (c ^ b) - _rot_array(b, 24)
    result: U32 = c.astype(np.uint32)
    return result


def hash_to_float_array(*keys: ArrayLike) -> F32:
    import numpy as np

    result: F32 = hash_uint_array(*keys).astype(np.float32) / np.float32(_TWO_32)
    return result


def random_float_array(min_value: ArrayLike, max_value: ArrayLike, id: ArrayLike, seed: ArrayLike) -> F32:
    import numpy as np

    lo = np.asarray(min_value, dtype=np.float32)
    hi = np.asarray(max_value, dtype=np.float32)
    with np.errstate(over="ignore", invalid="ignore"):
        result: F32 = (hash_to_float_array(seed, id) * (hi - lo) + lo).astype(np.float32)
    return result


def random_vector_array(min_value: ArrayLike, max_value: ArrayLike, id: ArrayLike, seed: ArrayLike) -> F32:
    """Shape (..., 3): the ids' shape, then x, y, z. min and max broadcast against (..., 3)."""
    import numpy as np

    lo = np.asarray(min_value, dtype=np.float32)
    hi = np.asarray(max_value, dtype=np.float32)
    ids, seeds = np.broadcast_arrays(_u32(id), _u32(seed))
    unit = np.stack([hash_to_float_array(seeds, ids, k) for k in range(3)], axis=-1)
    with np.errstate(over="ignore", invalid="ignore"):
        result: F32 = (unit * (hi - lo) + lo).astype(np.float32)
    return result


def random_int_array(
    min_value: ArrayLike,
    max_value: ArrayLike,
    id: ArrayLike,
    seed: ArrayLike,
    *,
    blender: tuple[int, int] = (5, 0),
) -> npt.NDArray[np.int32]:
    """`random_int` over arrays; `blender` picks the version's formula (5.0 and 4.2 differ)."""
    import numpy as np

    lo = np.asarray(min_value).astype(np.int64)
    hi = np.asarray(max_value).astype(np.int64)
    if blender < (5, 0):
        span = _i32_array(hi + 1 - lo)  # C int arithmetic wraps
        with np.errstate(over="ignore", invalid="ignore"):
            value = hash_to_float_array(id, seed) * span.astype(np.float32) + _i32_array(lo).astype(np.float32)
            floored = np.floor(value).astype(np.float64)
        ok = np.isfinite(floored) & (floored >= -2147483648.0) & (floored < 2147483648.0)
        legacy: npt.NDArray[np.int32] = np.where(ok, floored, -2147483648.0).astype(np.int32)
        return legacy
    lo, hi = _i32_array(lo).astype(np.int64), _i32_array(hi).astype(np.int64)
    lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
    count = (hi - lo + 1) & _MASK
    h = hash_uint_array(id, seed).astype(np.int64)
    offset = np.where(count == 0, h, h % np.where(count == 0, 1, count))
    result: npt.NDArray[np.int32] = _i32_array(lo + offset)
    return result


def _i32_array(v: npt.NDArray[np.int64]) -> npt.NDArray[np.int32]:
    """int64 values wrapped to int32, as C's two's complement arithmetic gives them."""
    import numpy as np

    wrapped: npt.NDArray[np.int32] = (v & _MASK).astype(np.uint32).view(np.int32)
    return wrapped


def random_bool_array(probability: ArrayLike, id: ArrayLike, seed: ArrayLike) -> npt.NDArray[np.bool_]:
    import numpy as np

    result: npt.NDArray[np.bool_] = hash_to_float_array(id, seed) <= np.asarray(probability, dtype=np.float32)
    return result
