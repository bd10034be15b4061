"""Inputs computed outside a node's range (issue 13): one rule in the live model, the baked targets
and the check, the rule Blender follows (tests/test_conformance.py compares it with bpy)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import check
from hypothesis import given, settings
from hypothesis import strategies as st

from proc3d import PCGError
from proc3d.diagnostics import Source
from proc3d.driver import compile_program
from proc3d.geometry.evaluate import evaluate
from proc3d.geometry.model import Model
from proc3d.ir.passes import PipelineOptions, run_pipeline
from proc3d.ir.table import ALL
from proc3d.ir.types import INT


def test_every_ranged_count_says_what_happens_below_its_minimum():
    # A count is never handed to a kernel below its minimum as it is: Blender refuses, clamps or
    # passes through there, and a kernel given -5 vertices would crash. A count's minimum is never
    # negative; an int ranged below zero (a random seed, hashed as it is) is no count.
    for node in ALL:
        for i in node.inputs:
            if i.type == INT and i.min is not None and i.min >= 0:
                assert i.below != "raw", f"{node.name}.{i.name}"


PROGRAM = """\
in n = 8 [-3, 12]
in r = 0.5 [-1, 1]
in w = 1.0 [-1, 2]
in k = 2 [-2, 4]
a = cylinder(radius=r, vertices=n, side_segments=k) |> T(3, 0, 0)
b = curve_to_mesh(curve_circle(radius=1, resolution=n), curve_circle(radius=0.2, resolution=n - 4))
c = curve_to_mesh(fillet(rectangle(width=w, height=1), radius=r * 0.2, count=k)) |> T(0, 3, 0)
d = ico_sphere(radius=r, subdivisions=k) |> T(-3, 0, 0)
e = array(cube(size=0.2, vertices_x=k + 1), n - 6, (0.3, 0, 0)) |> T(0, -3, 0)
out join(a, b, c, d, e)
"""


def _baked(values: dict[str, object]) -> tuple[np.ndarray, list[str]]:
    program, _ = compile_program(Source(PROGRAM, "p.pcg"), "ir", values)
    return evaluate(program).vertices, sorted(w.message for w in program.warnings if w.code == "PCG110")


@settings(max_examples=60, deadline=None)
@given(
    st.integers(-3, 12),
    st.floats(-1, 1, allow_nan=False, width=32),
    st.floats(-1, 2, allow_nan=False, width=32),
    st.integers(-2, 4),
)
def test_the_live_model_and_the_baked_targets_agree(n, r, w, k):
    values = {"n": n, "r": r, "w": w, "k": k}
    model = Model(check(PROGRAM))
    model.set(**values)
    live = model.mesh().vertices
    baked, notes = _baked(values)
    np.testing.assert_allclose(live, baked, atol=1e-9)
    assert sorted({d.message for d in model.warnings}) == sorted(set(notes))


def test_the_ranges_pass_rewrites_what_blender_would():
    prog = check("in n = 5 [0, 10]\nin k = 1 [-2, 4]\nout join(cylinder(vertices=n - 3), torus(1, 0.2, k, 8))\n")
    baked = run_pipeline(prog, PipelineOptions(native=frozenset(), values={}, bake=True))  # as --target stl
    (cyl_gone,) = [w for w in baked.warnings if w.code == "PCG110" and "cylinder" in w.message]
    assert "is empty" in cyl_gone.message and cyl_gone.span is not None and cyl_gone.span.line == 3
    assert not any(op.name == "cylinder" for op in baked.live())  # made nothing: the join lost it
    circles = [op for op in baked.live() if op.name == "curve_circle"]
    assert sorted(int(op.operands[1].value) for op in circles) == [3, 8]  # resolution 1 became 3


def test_a_literal_out_of_range_is_still_an_error():
    with pytest.raises(PCGError) as err:
        check("out cylinder(vertices=2)\n")
    assert err.value.codes == ["PCG032"]


def test_a_negative_radius_mirrors_and_warns():
    prog = check("in r = 0.5 [-1, 1]\nout cylinder(radius=r, vertices=4)\n")
    model = Model(prog)
    model.set(r=-0.5)
    mirrored = model.mesh().vertices
    model.set(r=0.5)
    np.testing.assert_allclose(mirrored, model.mesh().vertices * np.array([-1.0, -1.0, 1.0]), atol=1e-12)
    model.set(r=-0.5)
    model.mesh()
    assert [w.code for w in model.warnings] == ["PCG110"]
