"""Lowering: what each surface construct becomes in the IR."""

from __future__ import annotations

import math
import re

from conftest import check, codes, lower

from proc3d.ir import table
from proc3d.ir.core import Op
from proc3d.ir.text import print_program
from proc3d.ir.types import VECTOR


def named(src: str, name: str = "x") -> Op:
    prog = check(src)
    return next(op for op, n in prog.names.items() if n == name)


def test_T_R_S_lower_to_transform_with_radians():
    x = named("x = cube() |> T(1, 2, 3) |> R(0, 0, 90) |> S(2)\nout x\n")
    assert x.name == "transform"
    _, t, r, s = x.operands
    assert s.value == (2.0, 2.0, 2.0) and t.value == (0.0, 0.0, 0.0) and r.value == (0.0, 0.0, 0.0)
    rot = x.operands[0]
    assert rot.name == "transform" and rot.operands[2].value[2] == math.radians(90)
    assert rot.operands[0].operands[1].value == (1.0, 2.0, 3.0)


def test_each_shorthand_fills_one_vector_input_of_its_node():
    # What the lowering reads of a shorthand's entry: the rest of the node keeps its defaults.
    for sugar in table.SUGAR:
        node = table.NODES[sugar.expands_to]
        into = node.input(sugar.into)
        assert into is not None and into.type == VECTOR, sugar.name
        assert node.input(sugar.inputs[0].name) is not None, sugar.name  # the geometry, by name
        rest = [i for i in node.inputs if i.name not in (sugar.into, sugar.inputs[0].name)]
        assert all(not i.required for i in rest), sugar.name
    assert [s.name for s in table.SUGAR if table.NODES[s.expands_to].input(s.into).angle] == ["R"]


def test_S_per_axis_and_keywords():
    x = named("x = S(cube(), 1, 2, 3)\nout x\n")
    assert x.operands[3].value == (1.0, 2.0, 3.0)
    y = named("y = S(cube(), z=4)\nout y\n", "y")
    assert y.operands[3].value == (1.0, 1.0, 4.0)
    assert codes("out S(cube(), 1, 2)\n") == ["PCG016"]


def test_rotation_by_a_parameter_is_converted_at_run_time():
    text = print_program(check("in a = 45.0\nout R(cube(), 0, 0, a)\n"))
    assert re.search(rf"= vector\.scale\(%\d+, {math.pi / 180!r}\) : vector", text)


def test_instance_rotation_is_in_degrees():
    x = named("x = instance(line(), cube(), rotation=(0, 90, 0))\nout x\n")
    assert x.operands[2].value == (0.0, math.pi / 2, 0.0)


def test_pipe_equals_a_call():
    a = named("x = fill(fillet(rectangle(), radius=0.1))\nout x\n")
    b = named("x = rectangle() |> fillet(radius=0.1) |> fill\nout x\n")
    assert a is b  # hash-consing: the same computation is the same op


def test_cse_merges_equal_subexpressions():
    prog = check("in h = 1.0\na = cylinder(depth=h * 2)\nb = cylinder(depth=h * 2) |> T(1, 0, 0)\nout join(a, b)\n")
    assert sum(1 for op in prog.body if op.name == "cylinder") == 1
    assert sum(1 for op in prog.body if op.name == "math.multiply") == 1


def test_switch_without_else_is_nothing_and_out_realizes_instances():
    prog = check("in on = true\nlegs = instance(line(), cube())\nout switch(on, legs)\n")
    out = prog.output
    assert out.name == "realize" and out.operands[0].name == "switch"
    assert out.operands[0].operands[2].name == "empty"


def test_number_broadcasts_to_vector_and_int_widens_to_float():
    x = named("in s = 2\nx = cube(size=s)\nout x\n")
    size = x.operands[0]
    assert size.name == "combine_xyz" and [o.attr("name") for o in size.operands] == ["s", "s", "s"]
    y = named("y = cylinder(radius=1)\nout y\n", "y")
    assert y.operands[0].value == 1.0 and isinstance(y.operands[0].value, float)


def test_vector_literal_with_parameters_is_combine_xyz():
    x = named("in w = 1.0\nx = cube(size=(w, 2 * w, 0.1))\nout x\n")
    assert x.operands[0].name == "combine_xyz"


def test_component_access_and_alias_presets():
    x = named("in v = (1, 2, 3)\nx = cube(size=v.z)\nout x\n")
    assert x.operands[0].name == "combine_xyz" and x.operands[0].operands[0].attr("axis") == "z"
    u = named("u = union(cube(), uv_sphere())\nout u\n", "u")
    assert u.name == "boolean" and u.attr("operation") == "union"
    assert codes('out union(cube(), uv_sphere(), operation="difference")\n') == ["PCG017"]


def test_lowered_nodes_stay_until_legalize():
    from proc3d.ir.passes import PipelineOptions, run_pipeline

    prog = lower('out torus() |> mirror(axis="z") |> array(3, (0, 0, 1))\n')
    kept = run_pipeline(prog)
    assert {"torus", "mirror", "array"} <= {op.name for op in kept.body}
    legal = run_pipeline(prog, PipelineOptions(native=frozenset()))
    names = {op.name for op in legal.body}
    assert not names & {"torus", "mirror", "array"}
    assert {"curve_to_mesh", "curve_circle", "flip_faces", "instance", "line", "realize"} <= names
    native = run_pipeline(prog, PipelineOptions(native=frozenset({"mirror"})))
    assert "mirror" in {op.name for op in native.body} and "torus" not in {op.name for op in native.body}


def test_names_bind_to_their_ops_and_first_name_wins():
    prog = check("seat = cube()\nalso_seat = cube()\nout join(seat, also_seat)\n")
    assert sorted(prog.names.values()) == ["seat"]


def test_several_errors_in_one_run():
    got = codes("a = cylnder()\nb = cube(raduis=1)\nc = undefined_thing\nout join(a, b, c)\n")
    assert got == ["PCG012", "PCG013", "PCG010"]


def test_one_error_per_mistake_no_cascade():
    # `a` fails; its users are skipped silently instead of reporting again.
    assert codes("a = cube(size=nope)\nb = a |> T(1, 0, 0)\nout join(a, b)\n") == ["PCG010"]


def test_used_before_definition_differs_from_unknown():
    assert codes("a = b\nb = cube()\nout a\n") == ["PCG011"]
    assert codes("a = bb\nb = cube()\nout a\n") == ["PCG010"]


def test_node_used_as_value_and_value_called():
    assert codes("out cube\n") == ["PCG010"]
    assert codes("a = cube()\nout a()\n") == ["PCG012"]


def test_warnings_for_unused_params_and_parts():
    assert codes("in w = 1.0\nin unused = 2\nx = cube(size=w)\nleftover = uv_sphere()\nout x\n") == [
        "PCG100",
        "PCG101",
    ]


def test_option_checks():
    assert codes('out cylinder(fill="ngons")\n') == ["PCG022"]
    assert codes("in f = 1.0\nout cylinder(fill=f)\n") == ["PCG023"]
    assert codes('out map_range(0.5, clamp="no") |> cube\n') == ["PCG023"]
    assert codes('out fill(rectangle(), "ngons")\n') == ["PCG016"]
    assert codes('out boolean(cube(), cube(), "union")\n') == ["PCG016"]
    assert codes('out cylinder(1, "ngon")\n') == ["PCG023"]


def test_int_parameter_ranges():
    assert codes("in n = 4 [3, 12]\nout cylinder(vertices=n)\n") == []
    assert codes("in n = 4 [3.5, 12]\nout cylinder(vertices=n)\n") == ["PCG031"]
    assert codes("in on = true [0, 1]\nout switch(on, cube())\n") == ["PCG031"]
    # Negative int ranges are valid; an int that only moves or sizes something warns (PCG105).
    assert codes("in n = -2 [-5, -1]\nout T(cube(), z=n)\n") == ["PCG105"]
    assert codes("in n = -2 [-5, -1]\nout cube(size=n)\n") == ["PCG105", "PCG102"]
    assert codes("in n = 4 [1, 12]\nout cylinder(vertices=n)\n") == ["PCG103"]


# ── newcomer hints: PCG105 and the table of common mistakes ───────────────────────────────────


def test_an_int_slider_that_only_feeds_floats_warns():
    assert codes("in x = 1 [0, 2]\nout cube(size=x)\n") == ["PCG105"]
    assert codes("in a = 45 [0, 90]\nout cube() |> R(0, 0, a)\n") == ["PCG105"]
    assert codes("in n = 2 [1, 5]\nout switch(n > 2, cube(size=n * 2))\n") == ["PCG105"]


def test_an_int_that_reaches_a_count_anywhere_does_not_warn():
    assert codes("in n = 8 [3, 64]\nout cylinder(vertices=n)\n") == []
    assert codes("in n = 8 [3, 64]\nout cylinder(radius=n, vertices=n + 1)\n") == []  # through int math
    assert codes("in n = 4 [3, 9]\nm = switch(true, n, 3) * 2\nout cylinder(vertices=m, depth=n)\n") == []
    assert codes("in n = 3 [1, 5]\nout array(cube(), count=n, offset=(n, 0, 0))\n") == []
    # Without a range there is no slider step to speak of; a float is what was asked for.
    assert codes("in x = 1\nout cube(size=x)\n") == [] and codes("in x = 1.0 [0, 2]\nout cube(size=x)\n") == []


def test_the_int_slider_hint_spells_out_the_float_parameter():
    (w,) = check("in x = 1 [0, 2]\nout cube(size=x)\n").warnings
    assert w.help == "for a continuous slider write the default with a decimal point: in x = 1.0 [0, 2]"
    assert w.span is not None and (w.span.line, w.span.col, w.span.end_col) == (1, 4, 5)
    assert codes("in x = 1.0 [0, 2]\nout cube(size=x)\n") == []  # and the fix is quiet


def hint(src: str) -> str | None:
    from proc3d.diagnostics import PCGError

    try:
        check(src)
    except PCGError as err:
        return err.diagnostics[0].help
    raise AssertionError("no error")


def test_names_from_other_tools_get_pcgs_way_of_saying_it():
    assert "T(g, x, y, z)" in str(hint("out translate(cube(), (1, 0, 0))\n"))
    assert "transform(g, translation=" in str(hint("out cube() |> move(1, 0, 0)\n"))
    assert "R(g, x, y, z)" in str(hint("out rotate(cube(), (0, 0, 90))\n"))
    assert "S(g, s)" in str(hint("out scale(cube(), 2)\n"))  # scale is a node, of vectors
    assert (
        hint("out cylinder(height=2)\n")
        == "cylinder calls it 'depth' (its length along Z, Blender's name): cylinder(depth=…)"
    )
    assert "'depth'" in str(hint("out cone(height=2)\n"))
    assert "'vertices'" in str(hint("out cylinder(segments=8)\n"))  # not did-you-mean's side_segments
    assert str(hint("out box(width=2)\n")).startswith("box calls it 'size'")  # an alias, by its name
    # Everything else still gets did-you-mean.
    assert hint("out cylnder()\n") == "did you mean 'cylinder'?"
    assert hint("out cylinder(raduis=1)\n") == "did you mean 'radius'?"


def test_the_mistakes_table_agrees_with_the_node_table():
    from proc3d.ir import mistakes, table

    def node(name: str):
        return next(n for fs in table.FUNCTIONS.values() for n in fs if (n.overload or n.name) == name)

    for (name, wrong), (right, _) in mistakes.ARGUMENTS.items():
        nd = node(name)
        real = {i.name for i in nd.inputs} | {o.name for o in nd.options}
        assert wrong not in real and right in real, (name, wrong, right)
    for name, text in mistakes.NODES.items():
        # A hint never shadows a real node, except the math nodes people hand geometry to.
        assert name not in table.FUNCTIONS or name in ("scale", "add", "subtract"), name
        for called in re.findall(r"\b([A-Za-z_]\w*)\(", text):
            assert called in table.FUNCTIONS or called in table.SUGARS, (name, called)


def test_pi_and_tau_are_constants_a_program_may_shadow():
    prog = check("in n = 6.0 [3, 12]\nout cylinder(radius=tau / n, depth=pi)\n")
    cyl = next(op for op in prog.body if op.name == "cylinder")
    assert cyl.operands[1].is_const and cyl.operands[1].value == math.pi
    divide = cyl.operands[0]
    assert divide.name == "math.divide" and divide.operands[0].value == math.tau
    # A program that defined pi before it existed keeps its own (no program changes meaning).
    mine = check("pi = 3\nout cube(size=pi)\n")
    assert next(op for op in mine.body if op.name == "cube").operands[0].value == (3.0, 3.0, 3.0)
    assert codes("in tau = 1.0 [0, 2]\nout cube(size=tau)\n") == []


def test_a_misspelt_constant_is_suggested():
    from proc3d.diagnostics import PCGError, Source
    from proc3d.driver import check_source

    try:
        check_source(Source("out cube(size=tua)\n", "t.pcg"))
    except PCGError as err:
        (d,) = err.diagnostics
        assert d.code == "PCG010" and d.help == "did you mean 'tau'?"
    else:
        raise AssertionError("tua compiled")
