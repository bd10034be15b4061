"""The library API that build scripts use: proc3d.parse, check, compile."""

from __future__ import annotations

import pytest
from conftest import ROOT

import proc3d

TABLE = (ROOT / "examples" / "table.pcg").read_text()


def test_parse_returns_the_tree():
    m = proc3d.parse(TABLE, "table.pcg")
    assert m.filename == "table.pcg" and m.statements


def test_check_returns_typed_program_and_params():
    prog = proc3d.check(TABLE, filename="table.pcg")
    assert prog.name == "table" and str(prog.output.type) == "mesh"
    names = [p.name for p in prog.params]
    assert "legs_on" in names and prog.param("legs_on") is not None
    assert prog.warnings == ()


def test_compile_bakes_overrides():
    out = proc3d.compile(TABLE, "ir", params={"legs_on": False})
    assert isinstance(out, str) and "switch" not in out and "param" not in out
    with pytest.raises(proc3d.PCGError) as err:
        proc3d.compile(TABLE, "ir", params={"legs_on": 3})
    assert err.value.codes == ["PCG051"]


def test_compile_unknown_target_is_a_diagnostic():
    with pytest.raises(proc3d.PCGError) as err:
        proc3d.compile(TABLE, "usdz")
    (d,) = err.value.diagnostics
    assert d.code == "PCG300" and d.help is not None and "ir" in d.help


def test_errors_are_exceptions_with_diagnostics():
    with pytest.raises(proc3d.PCGError) as err:
        proc3d.check("a = cube(\nout a\n")
    assert isinstance(err.value, Exception)
    assert err.value.diagnostics[0].code == "PCG001"
    assert "error[PCG001]" in str(err.value)


def test_deterministic_output():
    a = proc3d.compile(TABLE, "ir", params={"leg_height": 1.2})
    b = proc3d.compile(TABLE, "ir", params={"leg_height": 1.2})
    assert a == b


def test_the_model_gives_the_curves_mesh_leaves_out_each_with_its_part(tmp_path):
    path = tmp_path / "frame.pcg"
    path.write_text(
        "in w = 2.0 [1, 3]\noutline = rectangle(w, 1)\npath = curve_line(start=(0, 0, 0), end=(0, 0, 1))\n"
        "body = cube()\nout join(outline, path, body)\n"
    )
    model = proc3d.load(str(path))
    splines = model.curves().splines
    assert [(s.part, s.cyclic, len(s.points)) for s in splines] == [("outline", True, 4), ("path", False, 2)]
    assert len(model.mesh().vertices) == 8 and model.mesh().parts == ("body",)
    model.set(w=3.0)
    assert float(model.curves().splines[0].points[:, 0].max()) == 1.5  # live, as the mesh is
