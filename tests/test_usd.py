"""Target usd: opened and validated with usd-core; bounds and drawn faces equal the reference
evaluator's, also for each variant; parameters as userProperties; hostile strings kept as data."""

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


def tessellate(prim: Usd.Prim):
    """A gprim as Blender would mesh it, from its USD size and the PCG resolution it carries."""
    from proc3d.geometry import primitives as prim_

    attr = prim.GetAttribute
    if prim.IsA(UsdGeom.Cube):
        s = attr("size").Get()
        return prim_.cube((s, s, s), 2, 2, 2).mesh
    if prim.IsA(UsdGeom.Cylinder) or prim.IsA(UsdGeom.Cone):
        r, h, n = attr("radius").Get(), attr("height").Get(), attr("pcg:vertices").Get()
        top = 0.0 if prim.IsA(UsdGeom.Cone) else r  # USD's cone: apex up, centred
        return prim_.cone(top, r, h, n, 1, 1, "ngon", -h / 2).mesh
    if prim.IsA(UsdGeom.Sphere):
        return prim_.uv_sphere(attr("radius").Get(), attr("pcg:segments").Get(), attr("pcg:rings").Get()).mesh
    if prim.IsA(UsdGeom.Mesh):
        mesh = UsdGeom.Mesh(prim)
        from proc3d.geometry.data import Mesh

        counts = np.array(mesh.GetFaceVertexCountsAttr().Get(), dtype=np.int64)
        corners = np.array(mesh.GetFaceVertexIndicesAttr().Get(), dtype=np.int64)
        return Mesh(np.array(mesh.GetPointsAttr().Get(), dtype=float), counts, corners)
    return None


def realized_faces(prim: Usd.Prim) -> int:
    """Faces the stage draws: meshes once, a PointInstancer's prototypes once per instance."""
    if prim.IsA(UsdGeom.PointInstancer):
        n = len(UsdGeom.PointInstancer(prim).GetPositionsAttr().Get() or [])
        protos = prim.GetChild("Prototypes")
        return n * sum(realized_faces(c) for c in protos.GetChildren())
    shape = tessellate(prim)
    own = len(shape.face_sizes) if shape is not None else 0
    return own + sum(realized_faces(c) for c in prim.GetChildren())


def world_points(prim: Usd.Prim, xf: np.ndarray) -> list[np.ndarray]:
    """Every drawn vertex in world space: meshes through their transforms, instancers expanded."""
    local = np.array(UsdGeom.Xformable(prim).GetLocalTransformation()) if prim.IsA(UsdGeom.Xformable) else np.eye(4)
    here = local @ xf  # USD matrices act on row vectors
    if prim.IsA(UsdGeom.PointInstancer):
        inst = UsdGeom.PointInstancer(prim)
        mats = inst.ComputeInstanceTransformsAtTime(Usd.TimeCode.Default(), Usd.TimeCode.Default())
        protos = prim.GetChild("Prototypes").GetChildren()
        return [p for m in mats for c in protos for p in world_points(c, np.array(m) @ here)]
    out = []
    shape = tessellate(prim)
    if shape is not None and len(shape.vertices):
        pts = shape.vertices
        out.append(np.c_[pts, np.ones(len(pts))] @ here)
    for c in prim.GetChildren():
        out += world_points(c, here)
    return out


def world_triangles(prim: Usd.Prim, xf: np.ndarray) -> list[np.ndarray]:
    """Every drawn triangle (n × 3 × 3) in world space, gprims tessellated at their PCG resolution."""
    from proc3d.geometry.data import triangulate

    local = np.array(UsdGeom.Xformable(prim).GetLocalTransformation()) if prim.IsA(UsdGeom.Xformable) else np.eye(4)
    here = local @ xf
    if prim.IsA(UsdGeom.PointInstancer):
        inst = UsdGeom.PointInstancer(prim)
        mats = inst.ComputeInstanceTransformsAtTime(Usd.TimeCode.Default(), Usd.TimeCode.Default())
        protos = prim.GetChild("Prototypes").GetChildren()
        return [t for m in mats for c in protos for t in world_triangles(c, np.array(m) @ here)]
    out = []
    shape = tessellate(prim)
    if shape is not None and len(shape.face_sizes):
        pts = (np.c_[shape.vertices, np.ones(len(shape.vertices))] @ here)[:, :3]
        out.append(pts[triangulate(shape)])
    for c in prim.GetChildren():
        out += world_triangles(c, here)
    return out


def assert_same_surface(stage: Usd.Stage, ours, where: str) -> None:
    """The stage's tessellated surface against the reference mesh: signed volume within 1e-3
    relative (or 1e-9 absolute for sheets) and symmetric Chamfer distance within 1e-3 of the
    bounding diagonal, the tolerances of the OpenSCAD round trip."""
    gaps, _ = surface_gaps_of(stage, ours)
    assert gaps == [], where


def surface_gaps_of(stage: Usd.Stage, ours) -> tuple[list[str], float]:
    """meshcompare.surface_gaps of the tessellated stage (bounds are checked on their own)."""
    from meshcompare import surface_gaps

    from proc3d.geometry.data import triangulate

    tris = np.concatenate(world_triangles(stage.GetDefaultPrim(), np.eye(4)))
    theirs = (tris.reshape(-1, 3), np.arange(len(tris) * 3).reshape(-1, 3))
    return surface_gaps((ours.vertices, triangulate(ours)), theirs, bounds=False, volume_atol=1e-9, samples=1000)


def bounds(stage: Usd.Stage) -> tuple[np.ndarray, np.ndarray]:
    # BBoxCache's bound of a rotated part is the box around its rotated extent box: not tight.
    # The tight bounds come from the points; BBoxCache's must contain them.
    pts = np.concatenate(world_points(stage.GetDefaultPrim(), np.eye(4)))[:, :3]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    box = UsdGeom.BBoxCache(Usd.TimeCode.Default(), ["default"]).ComputeWorldBound(stage.GetDefaultPrim())
    r = box.ComputeAlignedRange()
    assert (np.array(r.GetMin()) <= lo + ATOL).all() and (np.array(r.GetMax()) >= hi - ATOL).all()
    return lo, hi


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
            lo, hi = bounds(stage)
            np.testing.assert_allclose(lo, ours.vertices.min(0), atol=ATOL)
            np.testing.assert_allclose(hi, ours.vertices.max(0), atol=ATOL)
        assert realized_faces(root) == len(ours.face_sizes)
        if len(ours.face_sizes):
            assert_same_surface(stage, ours, f"{path.stem} {setting}")
        # The hierarchy uses the PCG names of the parts.
        prim_names = {p.GetName() for p in stage.Traverse()}
        assert {n for n in set(ours.face_parts) if n} <= prim_names | {prog.name}


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_each_variant_matches_the_switch_flipped(tmp_path, path):
    prog = check_source(Source(path.read_text(), str(path)))
    stage = open_stage(tmp_path, str(compile_program(Source(path.read_text(), str(path)), "usd")[1]))
    holders = [p for p in stage.Traverse() if p.GetVariantSets().GetNames()]
    for holder in holders:
        for name in holder.GetVariantSets().GetNames():
            vset = holder.GetVariantSets().GetVariantSet(name)
            spec = prog.param(name)
            assert spec is not None and spec.type.name == "bool"
            assert vset.GetVariantNames() == ["off", "on"]
            assert vset.GetVariantSelection() == ("on" if spec.default else "off")
            vset.SetVariantSelection("off" if spec.default else "on")
            flipped = evaluate(prog, specialize.check_values(prog, {name: not spec.default}, Diagnostics()))
            if len(flipped.vertices):
                lo, hi = bounds(stage)
                np.testing.assert_allclose(lo, flipped.vertices.min(0), atol=ATOL, err_msg=name)
                np.testing.assert_allclose(hi, flipped.vertices.max(0), atol=ATOL, err_msg=name)
            assert realized_faces(stage.GetDefaultPrim()) == len(flipped.face_sizes), name
            if len(flipped.face_sizes):
                assert_same_surface(stage, flipped, f"{path.stem} {name} flipped")
            vset.SetVariantSelection("on" if spec.default else "off")


def test_table_has_a_legs_variant(tmp_path):
    path = ROOT / "examples" / "table.pcg"
    stage = open_stage(tmp_path, str(compile_program(Source(path.read_text(), str(path)), "usd")[1]))
    assert any(p.GetVariantSets().HasVariantSet("legs_on") for p in stage.Traverse())


def test_instancing_is_a_point_instancer(tmp_path):
    path = ROOT / "examples" / "table.pcg"
    _, text = compile_program(Source(path.read_text(), str(path)), "usd")
    stage = open_stage(tmp_path, str(text))
    instancers = [UsdGeom.PointInstancer(p) for p in stage.Traverse() if p.IsA(UsdGeom.PointInstancer)]
    assert len(instancers) == 1 and len(instancers[0].GetPositionsAttr().Get()) == 4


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
    assert [p.GetName() for p in stage.Traverse()] == ["evil", "cube_1"]  # the program is named evil


def test_deterministic():
    path = ROOT / "examples" / "bed.pcg"
    a = compile_program(Source(path.read_text(), str(path)), "usd")[1]
    b = compile_program(Source(path.read_text(), str(path)), "usd")[1]
    assert a == b


@pytest.mark.parametrize("ext", ["usdc", "usdz"])
def test_binary_formats_by_extension(tmp_path, ext):
    import subprocess
    import sys

    out = tmp_path / f"table.{ext}"
    r = subprocess.run(
        [sys.executable, "-m", "proc3d.cli", str(ROOT / "examples" / "table.pcg"), "--target", "usd", "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    data = out.read_bytes()
    assert data[:8] == b"PXR-USDC" if ext == "usdc" else data[:2] == b"PK"
    stage = Usd.Stage.Open(str(out))
    assert stage.GetDefaultPrim().GetName() == "table" and validation_errors(stage) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]  # no temporary file left


def test_native_gprims_tessellate_to_the_reference(tmp_path):
    src = (
        "in r = 0.3 [0.1, 1]\n"
        "box = cube(size=(1, 2, 3)) |> T(2, 0, 0)\n"
        "post = cylinder(radius=r, depth=2, vertices=12)\n"
        "tip = cone(radius_bottom=r, depth=1, vertices=10) |> T(0, 0, 1)\n"
        "ball = uv_sphere(radius=0.5, segments=8, rings=5) |> T(-2, 0, 0)\n"
        "out join(box, post, tip, ball)\n"
    )
    prog = check_source(Source(src, "gprims.pcg"))
    stage = open_stage(tmp_path, str(compile_program(Source(src, "gprims.pcg"), "usd")[1]))
    assert validation_errors(stage) == []
    kinds = sorted(p.GetTypeName() for p in stage.Traverse() if p.IsA(UsdGeom.Gprim))
    assert kinds == ["Cone", "Cube", "Cylinder", "Sphere"]
    ours = evaluate(prog)
    theirs = np.concatenate(world_points(stage.GetDefaultPrim(), np.eye(4)))[:, :3]
    assert len(theirs) == len(ours.vertices)
    gap = np.linalg.norm(theirs[:, None] - ours.vertices[None], axis=2).min(axis=1).max()
    assert gap < ATOL  # every tessellated gprim vertex lies on a reference vertex
    assert realized_faces(stage.GetDefaultPrim()) == len(ours.face_sizes)


CLASHES = [
    # the case: the second `a` was renamed a_1, beside the program's own a_1
    ("a = cube()\na_1 = cube(size=2)\nout join(a, a, a_1)\n", 3),
    # unnamed parts are named after their node and a counter (cube_1…), which a PCG name may take
    ("cube_1 = cube(size=2)\ncube_2 = cube(size=3)\nout join(cube(), cube_1, cube(), cube_2, cube_1)\n", 5),
    ("a = cube() |> T(1, 0, 0)\na_1 = a |> T(0, 1, 0)\na_2 = join(a, a_1)\nout join(a_2, a, a_1, a_2)\n", 6),
]


@pytest.mark.parametrize(("src", "gprims"), CLASHES)
def test_sibling_prims_get_unique_names(tmp_path, src, gprims):
    stage = open_stage(tmp_path, str(compile_program(Source(src, "clash.pcg"), "usd")[1]))
    assert validation_errors(stage) == []
    prims = list(stage.Traverse())
    assert len([p for p in prims if p.IsA(UsdGeom.Gprim)]) == gprims  # none lost to a clash
    for prim in [stage.GetPseudoRoot(), *prims]:
        names = [c.GetName() for c in prim.GetChildren()]
        assert len(names) == len(set(names)), names


def test_a_clash_renames_the_repeat_not_the_named_part(tmp_path):
    stage = open_stage(tmp_path, str(compile_program(Source(CLASHES[0][0], "clash.pcg"), "usd")[1]))
    assert [c.GetName() for c in stage.GetDefaultPrim().GetChildren()] == ["a", "a_2", "a_1"]
