"""proc3d.ir.blender_hash against the real Random Value node of bpy 5.0 and 4.2, bit for bit.

One Blender process per version (tests/blender_random_values.py) evaluates every case; the floats
are compared as their float32 bit patterns, the ints and bools with ==. The scalar functions are
checked against the array ones here, and against Blender through them.
"""

from __future__ import annotations

import pathlib
import subprocess

import numpy as np
import pytest
from conftest import ROOT

from proc3d.ir import blender_hash as bh

M = 4096  # points per attribute case
LINE_COUNT = 2000
I32 = np.iinfo(np.int32)
EDGE_INTS = [I32.min, I32.min + 1, -(2**24) - 1, -65536, -10001, -10000, -1, 0, 1, 2, 10000, 10001, 2**24, 2**24 + 1]
EDGE_INTS += [2**31 - 2, I32.max]


def _ints(rng: np.random.Generator, small: int) -> np.ndarray:
    """Ids or seeds: a run from 0, some negatives, the edges of int32, then any int32."""
    parts = [np.arange(small), -np.arange(1, small // 2), np.array(EDGE_INTS)]
    head = np.concatenate(parts)
    tail = rng.integers(I32.min, I32.max, M - len(head), endpoint=True)
    return np.concatenate([head, tail]).astype(np.int32)


def _floats(rng: np.random.Generator, shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """min and max: ordinary, reversed (min > max), equal, far from zero, and a few that overflow."""
    lo = rng.uniform(-10, 10, shape)
    hi = rng.uniform(-10, 10, shape)  # about half of these are below lo
    n = shape[0]
    hi[: n // 16] = lo[: n // 16]
    lo[n // 16 : n // 8] *= 1e6
    hi[n // 16 : n // 8] = lo[n // 16 : n // 8] + rng.uniform(0, 1, hi[n // 16 : n // 8].shape)
    lo[n // 8 : n // 8 + 8], hi[n // 8 : n // 8 + 8] = -3e38, 3e38  # max - min overflows to inf
    return lo.astype(np.float32), hi.astype(np.float32)


def _int_ranges(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    lo = rng.integers(-100, 100, M, endpoint=True)
    hi = rng.integers(-100, 100, M, endpoint=True)  # reversed about half the time
    hi[: M // 16] = lo[: M // 16]
    big = slice(M // 16, M // 8)
    lo[big] = rng.integers(-100000, 100000, M // 16)
    hi[big] = rng.integers(-100000, 100000, M // 16)
    huge = slice(M // 8, M // 8 + M // 16)  # beyond the sockets' soft range, as a field may be
    lo[huge] = rng.integers(-(2**29), 2**29, M // 16)
    hi[huge] = rng.integers(-(2**29), 2**29, M // 16)
    return lo.astype(np.int32), hi.astype(np.int32)


def _attr_inputs() -> dict[str, dict[str, np.ndarray]]:
    """Per data type, each node input (by socket identifier) per point."""
    rng = np.random.default_rng(16)
    cases: dict[str, dict[str, np.ndarray]] = {}
    for dtype in ("FLOAT", "INT", "FLOAT_VECTOR", "BOOLEAN"):
        ids = _ints(rng, 1000)
        seeds = rng.permutation(_ints(rng, 200))
        inputs = {"ID": ids, "Seed": seeds}
        if dtype == "FLOAT":
            inputs["Min_001"], inputs["Max_001"] = _floats(rng, (M,))
        elif dtype == "INT":
            inputs["Min_002"], inputs["Max_002"] = _int_ranges(rng)
        elif dtype == "FLOAT_VECTOR":
            inputs["Min"], inputs["Max"] = _floats(rng, (M, 3))
        else:
            prob = rng.uniform(-0.1, 1.1, M).astype(np.float32)
            prob[:3] = 0.0, 0.5, 1.0
            exact = bh.hash_to_float_array(ids, seeds)  # the boundary of `<=`: equal, and just below
            prob[3:500] = exact[3:500]
            prob[500:1000] = np.nextafter(exact[500:1000], np.float32(-1))
            inputs["Probability"] = prob
        cases[dtype] = inputs
    return cases


ATTR_INPUTS = _attr_inputs()
LINE_SETTINGS: dict[str, list[dict[str, object]]] = {
    "FLOAT": [
        {"Seed": 0},
        {"Seed": -1, "Min_001": -2.5, "Max_001": 7.25},
        {"Seed": 10000, "Min_001": 5.0, "Max_001": -5.0},
        {"Seed": -10000, "Min_001": 1e6, "Max_001": 1e6 + 1},
        {"Seed": 123456, "Min_001": 0.1, "Max_001": 0.3},  # beyond the seed socket's range
    ],
    "INT": [
        {"Seed": 0},
        {"Seed": 7, "Min_002": -5, "Max_002": 5},
        {"Seed": -3, "Min_002": 10, "Max_002": -10},
        {"Seed": 42, "Min_002": -100000, "Max_002": 100000},
        {"Seed": 1, "Min_002": 3, "Max_002": 3},
        {"Seed": -123456, "Min_002": -2000000, "Max_002": 0},
    ],
    "FLOAT_VECTOR": [
        {"Seed": 0},
        {"Seed": 5, "Min": (-1.0, -2.0, -3.0), "Max": (1.0, 2.0, 3.0)},
        {"Seed": -9999, "Min": (1.0, 1.0, 1.0), "Max": (0.0, 0.0, 0.0)},
    ],
    "BOOLEAN": [
        {"Seed": 0},
        {"Seed": 3, "Probability": 0.1},
        {"Seed": -7, "Probability": 1.0},
        {"Seed": 2, "Probability": 0.0},
    ],
}
DEFAULTS = {"Min": (0.0, 0.0, 0.0), "Max": (1.0, 1.0, 1.0), "Min_001": 0.0, "Max_001": 1.0}
DEFAULTS |= {"Min_002": 0, "Max_002": 100, "Probability": 0.5, "Seed": 0}
SOCKETS = {
    "FLOAT": ("Min_001", "Max_001"),
    "INT": ("Min_002", "Max_002"),
    "FLOAT_VECTOR": ("Min", "Max"),
    "BOOLEAN": ("Probability",),
}


def expected(dtype: str, inputs: dict[str, np.ndarray], version: tuple[int, int] = (5, 0)) -> np.ndarray:
    ids, seeds = inputs["ID"], inputs["Seed"]
    if dtype == "FLOAT":
        return bh.random_float_array(inputs["Min_001"], inputs["Max_001"], ids, seeds)
    if dtype == "INT":
        return bh.random_int_array(inputs["Min_002"], inputs["Max_002"], ids, seeds, blender=version)
    if dtype == "FLOAT_VECTOR":
        return bh.random_vector_array(inputs["Min"], inputs["Max"], ids, seeds)
    return bh.random_bool_array(inputs["Probability"], ids, seeds)


def _run(tmp: pathlib.Path, python: str) -> dict[str, np.ndarray]:
    arrays: dict[str, object] = {f"attr_{t}/{k}": v for t, case in ATTR_INPUTS.items() for k, v in case.items()}
    arrays |= {f"line_{t}": np.array(s, dtype=object) for t, s in LINE_SETTINGS.items()}
    arrays["line_count"] = np.array(LINE_COUNT)
    np.savez(tmp / "in.npz", **arrays)  # type: ignore[arg-type]
    script = ROOT / "tests" / "blender_random_values.py"
    run = subprocess.run(
        [python, str(script), str(tmp / "in.npz"), str(tmp / "out.npz")], capture_output=True, text=True, timeout=900
    )
    assert run.returncode == 0, run.stderr[-4000:]
    with np.load(tmp / "out.npz") as z:
        return {k: z[k] for k in z.files}


@pytest.fixture(scope="module")
def blender50(tmp_path_factory: pytest.TempPathFactory, blender_python: str) -> dict[str, np.ndarray]:
    return _run(tmp_path_factory.mktemp("hash50"), blender_python)


@pytest.fixture(scope="module")
def blender42(tmp_path_factory: pytest.TempPathFactory, infinigen_python: str) -> dict[str, np.ndarray]:
    return _run(tmp_path_factory.mktemp("hash42"), infinigen_python)  # bpy 4.2.0 (tools/infinigen_env.sh)


@pytest.fixture(params=["5.0", "4.2"])
def blender(request: pytest.FixtureRequest) -> dict[str, np.ndarray]:
    result: dict[str, np.ndarray] = request.getfixturevalue("blender50" if request.param == "5.0" else "blender42")
    assert tuple(result["version"][:2]) == tuple(int(p) for p in request.param.split("."))
    return result


def assert_bits_equal(ours: np.ndarray, theirs: np.ndarray, where: str) -> None:
    """Exactly equal: float32 by bit pattern (so -0.0, inf and NaN count too), the rest by ==."""
    assert ours.shape == theirs.shape, where
    if ours.dtype == np.float32:
        ours, theirs = ours.view(np.uint32), theirs.astype(np.float32).view(np.uint32)
    bad = np.flatnonzero((ours != theirs).reshape(len(ours), -1).any(axis=1))
    assert not len(bad), (
        f"{where}: {len(bad)} differ, first at {bad[:5].tolist()}: {ours[bad[:5]]} vs {theirs[bad[:5]]}"
    )


@pytest.mark.parametrize("dtype", list(SOCKETS))
def test_fields_match_blender(dtype: str, blender: dict[str, np.ndarray]):
    inputs = ATTR_INPUTS[dtype]
    version = tuple(blender["version"][:2].tolist())
    assert_bits_equal(expected(dtype, inputs, version), blender[f"attr_{dtype}"], f"{dtype} from attributes")


def test_implicit_id_is_the_id_attribute(blender: dict[str, np.ndarray]):
    """ID left unlinked reads the geometry's `id` attribute where it has one (not the index)."""
    ids = ATTR_INPUTS["FLOAT"]["ID"]
    assert_bits_equal(bh.random_float_array(0.0, 1.0, ids, 0), blender["implicit_id"], "implicit ID")


def _held(dtype: str, setting: dict[str, object], flat: np.ndarray) -> dict[str, object]:
    """The socket values Blender held after the setting (sorted by identifier, vectors 3 wide)."""
    out: dict[str, object] = {}
    at = 0
    for ident in sorted(setting):
        width = 3 if ident in ("Min", "Max") else 1
        out[ident] = tuple(flat[at : at + 3].tolist()) if width == 3 else flat[at].item()
        at += width
    return out


@pytest.mark.parametrize(
    ("dtype", "k"), [(t, k) for t, settings in LINE_SETTINGS.items() for k in range(len(settings))]
)
def test_sockets_match_blender(dtype: str, k: int, blender: dict[str, np.ndarray]):
    setting = LINE_SETTINGS[dtype][k]
    held = _held(dtype, setting, blender[f"held_{dtype}_{k}"])
    assert held["Seed"] == setting["Seed"], "±10000 is only the seed socket's soft range"
    values = {**DEFAULTS, **held}
    ids = np.arange(LINE_COUNT)
    inputs = {"ID": ids, "Seed": np.full(LINE_COUNT, int(values["Seed"]))}  # type: ignore[call-overload]
    for ident in SOCKETS[dtype]:
        inputs[ident] = np.array(values[ident])
    version = tuple(blender["version"][:2].tolist())
    assert_bits_equal(expected(dtype, inputs, version), blender[f"line_{dtype}_{k}"], f"{dtype} with {setting}")


def test_scalar_equals_array():
    """The scalar functions give the array functions' values, as Python numbers."""
    for dtype, inputs in ATTR_INPUTS.items():
        want = expected(dtype, inputs)
        want_42 = expected(dtype, inputs, (4, 2))
        for i in range(0, M, 7):
            ident, seed = int(inputs["ID"][i]), int(inputs["Seed"][i])
            if dtype == "FLOAT":
                got = bh.random_float(float(inputs["Min_001"][i]), float(inputs["Max_001"][i]), ident, seed)
                assert np.float32(got).view(np.uint32) == want[i].view(np.uint32), i
            elif dtype == "INT":
                lo, hi = int(inputs["Min_002"][i]), int(inputs["Max_002"][i])
                assert bh.random_int(lo, hi, ident, seed) == want[i], i
                assert bh.random_int(lo, hi, ident, seed, blender=(4, 2)) == want_42[i], i
            elif dtype == "FLOAT_VECTOR":
                lo, hi = inputs["Min"][i].tolist(), inputs["Max"][i].tolist()
                vec = bh.random_vector((lo[0], lo[1], lo[2]), (hi[0], hi[1], hi[2]), ident, seed)
                assert (np.array(vec, dtype=np.float32).view(np.uint32) == want[i].view(np.uint32)).all(), i
            else:
                assert bh.random_bool(float(inputs["Probability"][i]), ident, seed) == want[i], i


def test_hash_keys_wrap_as_uint32():
    """A negative id hashes as its two's complement; the three arities differ."""
    assert bh.hash_uint(-1) == bh.hash_uint(2**32 - 1)
    assert bh.hash_uint(-5, 3) == bh.hash_uint(2**32 - 5, 3)
    assert bh.hash_uint(0) != bh.hash_uint(0, 0) != bh.hash_uint(0, 0, 0)
    assert bh.hash_uint_array(np.array([-1, 0]), 3).tolist() == [bh.hash_uint(-1, 3), bh.hash_uint(0, 3)]
    assert 0.0 <= bh.hash_to_float(12345, 678) <= 1.0


def test_known_values():
    """Values read from Blender (Mesh Line, ID = index, seed 0, the sockets' defaults): the integer
    formula changed between 4.2 and 5.0, the float one did not."""
    ids = range(5)
    assert [bh.random_int(0, 100, i, 0) for i in ids] == [53, 11, 80, 70, 1]  # 5.0.1
    assert [bh.random_int(0, 100, i, 0, blender=(4, 2)) for i in ids] == [86, 29, 23, 90, 71]  # 4.2.0
    floats = [0.8603127598762512, 0.842521071434021, 0.9748212099075317, 0.995642364025116, 0.5388943552970886]
    assert [bh.random_float(0.0, 1.0, i, 0) for i in ids] == floats  # both
