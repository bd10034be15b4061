"""Constant folding: every rule in the table fires on a case of its own and gives the right result."""

from __future__ import annotations

import math

import pytest
from conftest import lower
from hypothesis import example, given
from hypothesis import strategies as st

from proc3d.diagnostics import PCGError
from proc3d.ir.core import Program, format_value
from proc3d.ir.passes import fold
from proc3d.ir.passes.dce import run as dce
from proc3d.ir.text import print_program

# rule name -> (an expression for `x` in PCG, the folded IR line of x (or the op it folds to)).
# Rules named `node-trait` are derived from the traits of the node's table entry.
EMPTY, NO_CURVE, CUBE = "switch(1 > 2, cube())", "switch(1 > 2, rectangle())", "cube((1.0, 1.0, 1.0), 2, 2, 2)"
CASES: dict[str, tuple[str, str]] = {
    "const-fold": ("cube(size=(2 * 3 + 1) / 2)", "cube((3.5, 3.5, 3.5), 2, 2, 2)"),
    "math.add-identity": ("cube(size=w + 0)", "cube(%"),
    "math.subtract-identity": ("cube(size=w - 0)", "cube(%"),
    "math.multiply-identity": ("cube(size=1 * w)", "cube(%"),
    "math.divide-identity": ("cube(size=w / 1)", "cube(%"),
    "math.power-identity": ("cube(size=w ** 1)", "cube(%"),
    "math.power-absorbs": ("cube(size=w ** 0)", CUBE),
    "double-negation": ("cube(size=-(-w))", "cube(%"),
    "vector.add-identity": ("cube(size=v + (0, 0, 0))", "cube(@v, 2, 2, 2)"),
    "vector.subtract-identity": ("cube(size=v - (0, 0, 0))", "cube(@v, 2, 2, 2)"),
    "vector.multiply-identity": ("cube(size=(1, 1, 1) * v)", "cube(@v, 2, 2, 2)"),
    "vector.scale-identity": ("cube(size=v * 1.0)", "cube(@v, 2, 2, 2)"),
    "separate-combine": ("cube(size=(w, 2, 3).x)", "cube(%"),
    "scale-scale": ("cube(size=v * 2.0 * 0.5)", "cube(@v, 2, 2, 2)"),
    "combine-separate": ("cube(size=(v.x, v.y, v.z))", "cube(@v, 2, 2, 2)"),
    "logic.not-involution": ("switch(not not on, cube())", "switch(@on, "),
    "logic.and-identity": ("switch(on and true, cube())", "switch(@on, "),
    "logic.and-absorbs": ("join(switch(on and false, cube()), uv_sphere())", "uv_sphere("),
    "logic.or-identity": ("switch(false or on, cube())", "switch(@on, "),
    "logic.or-absorbs": ("join(switch(on or true, cube()), uv_sphere())", "join(%"),
    "switch-const": ("switch(1 < 2, cube(), uv_sphere())", CUBE),
    "switch-same": ("switch(on, cube(), cube())", CUBE),
    "transform-identity": ("cube() |> T(0, 0, 0) |> R(0, 0, 0) |> S(1)", CUBE),
    "translate-translate": ("cube() |> T(1, 0, 0) |> T(0, 2, 0)", "transform(%0, (1.0, 2.0, 0.0),"),
    "join-trivial": ("join(cube())", CUBE),
    "realize-nothing": ("realize(cube())", CUBE),
    "flip_faces-involution": ("flip_faces(flip_faces(cube()))", CUBE),
    "boolean[union]-identity": (f"union(cube(), {EMPTY})", CUBE),
    "boolean[difference]-identity": (f"difference(cube(), {EMPTY})", CUBE),
    "transform-empty-input": (f"join(cube(), {EMPTY} |> T(w, 0, 0))", CUBE),
    "instance-empty-input": (f"join(cube(), instance({EMPTY}, uv_sphere()))", CUBE),
    "set_position-empty-input": (f"join(cube(), set_position({EMPTY}, offset=(w, 0, 0)))", CUBE),
    "set_curve_radius-empty-input": (f"join(cube(), curve_to_mesh(set_curve_radius({NO_CURVE}, radius=w)))", CUBE),
    "delete-empty-input": (f"join(cube(), delete({EMPTY}, selection=index > 2))", CUBE),
    "translate_instances-empty-input": (
        f"join(cube(), realize(translate_instances({EMPTY}, translation=(w, 0, 0))))",
        CUBE,
    ),
    "rotate_instances-empty-input": (f"join(cube(), realize(rotate_instances({EMPTY}, rotation=(w, 0, 0))))", CUBE),
    "scale_instances-empty-input": (f"join(cube(), realize(scale_instances({EMPTY}, scale=(w, 1, 1))))", CUBE),
    "extrude-empty-input": (f"join(cube(), extrude({EMPTY}, w))", CUBE),
    "fillet-empty-input": (f"join(cube(), curve_to_mesh(fillet({NO_CURVE}, w), rectangle()))", CUBE),
    "fill-empty-input": (f"join(cube(), fill({NO_CURVE}))", CUBE),
    "curve_to_mesh-empty-input": (f"join(cube(), curve_to_mesh({NO_CURVE}, rectangle()))", CUBE),
    "resample_curve-empty-input": (f"join(cube(), curve_to_mesh(resample_curve({NO_CURVE}, 4), rectangle()))", CUBE),
    "trim_curve-empty-input": (f"join(cube(), curve_to_mesh(trim_curve({NO_CURVE}, w), rectangle()))", CUBE),
    "curve_to_points-empty-input": (f"join(cube(), curve_to_points({NO_CURVE}, 4))", CUBE),
    "boolean[difference]-empty-input": (f"join(cube(), difference({EMPTY}, uv_sphere()))", CUBE),
    "boolean[intersect]-empty-input": (f"join(cube(), intersect(uv_sphere(), {EMPTY}))", CUBE),
    "flip_faces-empty-input": (f"join(cube(), flip_faces({EMPTY}))", CUBE),
    "mirror-empty-input": (f"join(cube(), mirror({EMPTY}))", CUBE),
    "array-empty-input": (f"join(cube(), array({EMPTY}, 3))", CUBE),
    "merge_by_distance-empty-input": (f"join(cube(), merge_by_distance({EMPTY}))", CUBE),
    "subdivide_mesh-empty-input": (f"join(cube(), subdivide_mesh({EMPTY}))", CUBE),
    "convex_hull-empty-input": (f"join(cube(), convex_hull({EMPTY}))", CUBE),
    "mesh_to_curve-empty-input": (f"join(cube(), curve_to_mesh(mesh_to_curve({EMPTY})))", CUBE),
    "prism-empty-input": (f"join(cube(), prism({NO_CURVE}))", CUBE),
}
HEAD = "in w = 1.0\nin v = (1, 2, 3)\nin on = true\n"


def folded(expr: str, trace: list[str] | None = None) -> tuple[Program, str]:
    prog = lower(f"{HEAD}x = {expr}\nout join(x, uv_sphere(radius=w + v.x), switch(on, ico_sphere()))\n")
    out = dce(fold.run(prog, trace))
    return out, print_program(out)


def test_every_rule_has_a_case():
    assert set(CASES) == {r.name for r in fold.RULES}


@pytest.mark.parametrize("rule", sorted(CASES))
def test_rule(rule: str):
    expr, expect = CASES[rule]
    trace: list[str] = []
    prog, text = folded(expr, trace)
    assert rule in trace, f"{rule} did not fire; fired: {trace}"
    x = next(op for op, n in prog.names.items() if n == "x")
    line = next(ln for ln in text.splitlines() if ln.startswith("%x = "))
    assert line.split(" = ", 1)[1].startswith(expect), line
    assert x in prog.body


def test_fold_is_idempotent_and_keeps_names():
    prog, text = folded("cube(size=(w * 1 + 0, 2 + 3, 4)) |> T(0, 0, 0)")
    again = print_program(dce(fold.run(prog)))
    assert again == text
    assert "%x = cube(" in text


def test_fold_agrees_with_blender_safe_math():
    # Division by zero and the square root of a negative number give 0 in Blender.
    _, text = folded("cube(size=(1 / 0, sqrt(-4), 7 % 0))")
    assert "cube((0.0, 0.0, 0.0), 2, 2, 2)" in text
    _, text = folded("cube(size=(-7 % 3, round(2.5), round(-2.5)))")
    assert "cube((-1.0, 3.0, -2.0), 2, 2, 2)" in text


def test_a_result_no_socket_holds_is_an_error_at_its_node():
    # Issue 13: exp(1000) used to stay unfolded and reach glTF as NaN; now it is PCG034 at its span.
    with pytest.raises(PCGError) as err:
        folded("cube(size=exp(1000))")
    (d,) = err.value.diagnostics
    assert d.code == "PCG034" and "exp" in d.message
    assert d.span is not None and (d.span.line, d.span.col) == (4, 15)


def test_int_overflow_and_big_powers_are_bounded_errors():
    # 3 ** 2147483647 would be a billion-digit integer: operands of a float input are float32 first.
    for expr, name in (("2147483647 + 1", "add"), ("3 ** 2147483647", "power"), ("46341 * 46341", "multiply")):
        with pytest.raises(PCGError) as err:
            folded(f"cube(size={expr})")
        assert err.value.codes == ["PCG034"] and name in err.value.diagnostics[0].message


def test_a_dropped_branch_does_not_fail():
    # A constant switch drops the branch before its value matters, as Blender's lazy switch does.
    _, text = folded("switch(false, cube(size=exp(1000)), cube())")
    assert "exp" not in text


def test_int_folds_stay_ints():
    _, text = folded("cylinder(vertices=3 * 4 + 7 % 4 - abs(-1))")
    assert "cylinder(1.0, 2.0, 14, 1, 1)" in text


@given(
    st.floats(-1e6, 1e6, allow_nan=False),
    st.floats(-1e6, 1e6, allow_nan=False),
    st.sampled_from(["+", "-", "*", "/", "%", "min", "max"]),
)
@example(1.0, 2.324529393025096e-45, "/")  # found by hypothesis: a quotient beyond float32
def test_folding_matches_blender_float32_on_random_constants(a: float, b: float, op: str):
    from proc3d.ir import safe_math as sm

    expr = (
        f"{op}({format_value(a)}, {format_value(b)})"
        if op.isalpha()
        else f"({format_value(a)}) {op} ({format_value(b)})"
    )
    a, b = sm.f32(a), sm.f32(b)  # folding computes what Blender would: in float32
    want = {
        "+": a + b, "-": a - b, "*": a * b, "/": sm.divide(a, b), "%": sm.fmod(a, b),
        "min": min(a, b), "max": max(a, b),
    }[op]  # fmt: skip
    want = sm.f32(want)
    if not math.isfinite(want):  # 1 / 2.3e-45 leaves float32: a diagnostic at the node (PCG034)
        with pytest.raises(PCGError) as err:
            folded(f"cube(size={expr})")
        assert err.value.codes == ["PCG034"]
        return
    _, text = folded(f"cube(size={expr})")
    assert f"({format_value(float(want))}, {format_value(float(want))}, {format_value(float(want))})" in text


@pytest.mark.parametrize("after", ["transform()", "mirror", "realize", "T(0, 0, 1)"])
def test_a_folded_switch_narrows_the_types_downstream(after: str):
    # switch(false, mesh, curve) folds to the curve; the ops after it must be retyped to curve, not
    # keep mesh|curve (which failed verification with PCG061 before graph_rewrite re-derived types).
    from conftest import check

    program = check(f"outline = curve_circle()\nout switch(false, cube(), outline) |> {after}\n")
    assert str(program.output.type) == "curve"


def test_a_field_that_folds_to_a_constant_is_one_value_downstream():
    # index ** 0 is 1.0 for every element: the constant is one value, and the ops it feeds (a * 1.0,
    # the scale vector) are retyped from fields to single values, or verification fails (PCG061).
    from conftest import check

    program = check("in a = 1.0 [0, 2]\nout instance(line(count=3), cube(), scale=(index ** 0) * a) |> realize\n")
    assert not any("field" in str(op.type) for op in program.body)
