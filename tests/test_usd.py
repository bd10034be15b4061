"""Target usd (first version: baked meshes): opened and validated with usd-core, bounds and meshes
equal to the reference evaluator's, parameters as userProperties, hostile strings kept as data."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import EXAMPLES, ROOT

from proc3d.diagnostics import Diagnostics, Source
from proc3d.driver import check_source, compile_program
from proc3d.geometry.evaluate import evaluate
from proc3d.ir.passes import specialize

pxr = pytest.importorskip("pxr")
from pxr import Usd, UsdGeom, UsdValidation  # noqa: E402

ATOL = 1e-5  # points are float3 in USD


def open_stage(tmp_path, text: str) -> Usd.Stage:
    # A new file name each time: usd-core keeps opened layers in a registry by path.
    path = tmp_path / f"stage{len(list(tmp_path.glob('*.usda')))}.usda"
    path.write_text(text)
    stage = Usd.Stage.Open(str(path))
    assert stage is not None
    return stage


def validation_errors(stage: Usd.Stage) -> list[str]:
    ctx = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    return [e.GetMessage() for e in ctx.Validate(stage)]


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_examples_validate_and_match_the_evaluator(tmp_path, path):
    prog = check_source(Source(path.read_text(), str(path)))
    for setting in ({}, {p.name: not p.default for p in prog.params if p.type.name == "bool"}):
        _, text = compile_program(Source(path.read_text(), str(path)), "usd", setting)
        stage = open_stage(tmp_path, str(text))
        assert validation_errors(stage) == []
        assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z and UsdGeom.GetStageMetersPerUnit(stage) == 1
        root = stage.GetDefaultPrim()
        assert root.GetName() == prog.name
        ours = evaluate(prog, specialize.check_values(prog, setting, Diagnostics()))
        if len(ours.vertices):
            box = UsdGeom.BBoxCache(Usd.TimeCode.Default(), ["default"]).ComputeWorldBound(root).ComputeAlignedRange()
            np.testing.assert_allclose(box.GetMin(), ours.vertices.min(0), atol=ATOL)
            np.testing.assert_allclose(box.GetMax(), ours.vertices.max(0), atol=ATOL)
        meshes = [UsdGeom.Mesh(p) for p in root.GetChildren() if p.IsA(UsdGeom.Mesh)]
        assert sum(len(m.GetFaceVertexCountsAttr().Get()) for m in meshes) == len(ours.face_sizes)
        names = {m.GetPrim().GetName() for m in meshes}
        assert names == {n or f"{prog.name}_mesh" for n in set(ours.face_parts)}


def test_parameters_are_user_properties(tmp_path):
    path = ROOT / "examples" / "table.pcg"
    _, text = compile_program(Source(path.read_text(), str(path)), "usd", {"leg_height": 1.0})
    stage = open_stage(tmp_path, str(text))
    root = stage.GetDefaultPrim()
    attr = root.GetAttribute("userProperties:leg_height")
    assert attr.IsCustom() and attr.Get() == 1.0
    assert attr.GetCustomData() == {"default": 0.72, "label": "Leg height", "max": 1.5, "min": 0.2}
    assert root.GetAttribute("userProperties:legs_on").Get() is True


# A label that would close the string and open a prim, and a description with a backslash and
# quotes: both must come back from usd-core as the same strings, and no prim "evil" may exist.
HOSTILE = (
    'in width = 1.0 [0, 2] "x\\" ) def Xform \\"evil\\" { } ( \\"\\n#usda" "\\\\ back \\"slash\\""\n'
    "out cube(size=width)\n"
)


def test_hostile_strings_stay_strings(tmp_path):
    _, text = compile_program(Source(HOSTILE, "evil.pcg"), "usd")
    stage = open_stage(tmp_path, str(text))
    assert validation_errors(stage) == []
    data = stage.GetDefaultPrim().GetAttribute("userProperties:width").GetCustomData()
    assert data["label"] == 'x" ) def Xform "evil" { } ( "\n#usda'
    assert data["description"] == '\\ back "slash"'
    assert [p.GetName() for p in stage.Traverse()] == ["evil", "evil_mesh"]  # the program is named evil


def test_deterministic():
    path = ROOT / "examples" / "bed.pcg"
    a = compile_program(Source(path.read_text(), str(path)), "usd")[1]
    b = compile_program(Source(path.read_text(), str(path)), "usd")[1]
    assert a == b
