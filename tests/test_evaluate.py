"""The reference evaluator and the live-edit model: coverage, degenerate input, incremental edits, undo."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT, check

import proc3d
from proc3d.geometry import fields
from proc3d.geometry.evaluate import Evaluator, evaluate
from proc3d.geometry.kernels import KERNELS
from proc3d.ir.table import NODES
from proc3d.ir.types import GeometryType

TABLE = str(ROOT / "examples" / "table.pcg")


def test_every_geometry_node_has_a_kernel_or_a_lowering():
    # Field inputs are values the evaluator makes itself (geometry/fields.py), per consuming node.
    geometry = {
        n.name
        for n in NODES.values()
        if (isinstance(n.result, GeometryType) or n.fold is None)
        and n.category != "field input"
        and n.name not in fields.INPUTS  # the stored rotation, which the PCG name `rotation` reads
    }
    missing = {n for n in geometry if n not in KERNELS and NODES[n].lowering is None}
    assert missing == set()
    assert set(KERNELS) <= set(NODES)


@pytest.mark.parametrize(
    "src",
    [
        "out S(cube(), 0)",
        "out cylinder(radius=0, depth=0)",
        "out uv_sphere(radius=0)",
        "out join()",
        "in on = false\nout switch(on, cube())",
        "out instance(join(), cube())",
        "out realize(instance(line(count=1), join()))",
        "out curve_to_mesh(rectangle(width=0, height=0))",
        "out fill(fillet(rectangle(), radius=0, count=3))",
        "out extrude(grid(), 0)",
        "out array(cube(), 0)",
        "out torus(0, 0, 3, 3)",
    ],
)
def test_degenerate_geometry_gives_a_valid_mesh(src: str):
    mesh = evaluate(check(src + "\n"))
    assert mesh.vertices.ndim == 2 and mesh.vertices.shape[1] == 3
    assert np.isfinite(mesh.vertices).all()
    assert int(mesh.face_sizes.sum()) == len(mesh.corners)
    if len(mesh.corners):
        assert mesh.corners.max() < len(mesh.vertices)


def test_part_labels_follow_the_innermost_name():
    mesh = evaluate(
        check("leg = cylinder(vertices=4)\nlegs = instance(line(count=2), leg)\nseat = cube()\nout join(seat, legs)\n")
    )
    parts = mesh.face_parts
    assert parts[:6] == ["seat"] * 6 and set(parts[6:]) == {"leg"}
    assert len(parts) == len(mesh.face_sizes)


def test_mesh_api_and_trimesh():
    mesh = proc3d.load(TABLE).mesh()
    assert mesh.vertices.dtype == np.float64 and mesh.vertices.shape == (424, 3)
    assert len(mesh.faces) == len(mesh.face_sizes) == 221
    assert sorted(set(mesh.face_parts)) == ["legs", "top"]
    trimesh = pytest.importorskip("trimesh")
    tm = mesh.to_trimesh()
    assert isinstance(tm, trimesh.Trimesh) and len(tm.vertices) == 424


def test_set_undo_redo():
    model = proc3d.load(TABLE)
    base = model.mesh().vertices.copy()
    model.set(leg_height=1.0)
    taller = model.mesh().vertices.copy()
    assert taller[:, 2].max() > base[:, 2].max()
    model.set(legs_on=False)
    assert len(model.mesh().vertices) < len(taller)
    assert model.undo() and len(model.mesh().vertices) == len(taller)
    np.testing.assert_allclose(model.mesh().vertices, taller)
    assert model.undo()
    np.testing.assert_allclose(model.mesh().vertices, base)
    assert not model.undo()
    assert model.redo() and model.values["leg_height"] == 1.0
    np.testing.assert_allclose(model.mesh().vertices, taller)
    model.set(leg_height=0.5)
    assert not model.redo()  # a new edit drops the redo history


@pytest.mark.parametrize(
    ("values", "code"),
    [
        ({"leg_height": 99.0}, "PCG052"),
        ({"leg_height": "abc"}, "PCG051"),
        ({"nope": 1}, "PCG050"),
        ({"legs_on": 1}, "PCG051"),
    ],
)
def test_bad_values_leave_the_model_unchanged(values, code):
    model = proc3d.load(TABLE)
    before = model.mesh().vertices.copy()
    with pytest.raises(proc3d.PCGError) as err:
        model.set(leg_height=1.0, **values) if "leg_height" not in values else model.set(**values)
    assert code in err.value.codes
    assert model.values["leg_height"] == 0.72
    np.testing.assert_allclose(model.mesh().vertices, before)
    assert not model.undo()


def test_params_contract_matches_cli():
    model = proc3d.load(TABLE)
    names = [p["name"] for p in model.params]
    assert names[0] == "table_width" and all("value" in p and "min" in p for p in model.params)


def test_edits_recompute_only_what_depends_on_the_parameter():
    prog = check(TABLE and (ROOT / "examples" / "table.pcg").read_text())
    ev = Evaluator(prog)
    values = {p.name: p.default for p in prog.params}
    ev.run(values)
    before = dict(ev.values)
    ev.run({**values, "leg_height": 1.0}, changed={"leg_height"})
    changed = [op for op in ev.ops if ev.values[op] is not before[op]]
    unchanged = [op for op in ev.ops if ev.values[op] is before[op]]
    assert changed and unchanged
    assert all(op.name != "fillet" for op in changed)  # the top's outline does not depend on leg_height
    assert set(changed) <= set(ev.users["leg_height"])


@pytest.mark.parametrize(
    "src",
    ["cube()", "cylinder(vertices=7)", "cone()", "uv_sphere()", "ico_sphere(subdivisions=1)",
     "ico_sphere(subdivisions=3)", "torus()", "fill(rectangle()) |> extrude(0.3)",
     "difference(cube(), uv_sphere(radius=0.6))"],
)  # fmt: skip
def test_closed_shapes_face_outward(src: str):
    mesh = evaluate(check(f"out {src}\n"))
    total, start = 0.0, 0
    for n in mesh.face_sizes:
        f = mesh.vertices[mesh.corners[start : start + n]]
        start += n
        total += sum(float(np.dot(f[0], np.cross(f[k], f[k + 1]))) for k in range(1, n - 1))
    assert total > 0


def test_vertex_limit_refuses_before_allocating():
    with pytest.raises(proc3d.PCGError) as err:
        evaluate(check("out grid(vertices_x=10000, vertices_y=10000)\n"))
    assert err.value.codes == ["PCG400"] and "100,000,000" in err.value.diagnostics[0].message
    model = proc3d.load(TABLE, vertex_limit=100)
    with pytest.raises(proc3d.PCGError) as err:
        model.mesh()
    assert err.value.codes == ["PCG400"]
    assert len(proc3d.load(TABLE).mesh().vertices) == 424


EXAMPLE_PROGRAMS = {p.stem: check(p.read_text()) for p in sorted((ROOT / "examples").glob("*.pcg"))}


@pytest.mark.parametrize("name", sorted(EXAMPLE_PROGRAMS))
def test_any_in_range_setting_evaluates(name: str):
    # Property: every parameter setting the UI allows gives a valid mesh (or a clear PCG error).
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from proc3d.diagnostics import Diagnostics
    from proc3d.ir.passes import specialize

    prog = EXAMPLE_PROGRAMS[name]
    fields = {}
    for p in prog.params:
        if p.type.name == "bool":
            fields[p.name] = st.booleans()
        elif p.type.name == "int" and p.min is not None:
            fields[p.name] = st.integers(int(p.min), int(p.max))
        elif p.type.name == "float" and p.min is not None:
            fields[p.name] = st.floats(float(p.min), float(p.max), allow_nan=False)

    @settings(max_examples=15, deadline=None)
    @given(st.fixed_dictionaries(fields))
    def run(values):
        checked = specialize.check_values(prog, values, d := Diagnostics())
        assert not d.items
        try:
            mesh = evaluate(prog, checked)
        except proc3d.PCGError as err:
            assert err.codes == ["PCG400"]
            return
        assert np.isfinite(mesh.vertices).all()
        assert int(mesh.face_sizes.sum()) == len(mesh.corners)
        assert not len(mesh.corners) or int(mesh.corners.max()) < len(mesh.vertices)

    run()
