"""Every node's type rule, at the IR level (build + verify) and through PCG source."""

from __future__ import annotations

import pytest
from conftest import codes, lower

from proc3d.ir import table
from proc3d.ir.build import node
from proc3d.ir.core import Op, const, param
from proc3d.ir.passes import verify
from proc3d.ir.schema import NodeDef
from proc3d.ir.types import (
    ANY,
    BOOL,
    CURVE,
    FLOAT,
    GEOMETRY,
    INT,
    MESH,
    VECTOR,
    GeometryType,
    ScalarType,
    assignable,
    parse_type,
)

CUBE = node("cube", [const((1.0, 1.0, 1.0)), const(2), const(2), const(2)])
RECT = node("rectangle", [const(2.0), const(2.0)])


def operand_for(t: object, name: str) -> Op:
    if t in (MESH, GEOMETRY, ANY):
        return CUBE
    if t == CURVE:
        return RECT
    assert isinstance(t, ScalarType)
    return param(name, t)


# The result type of each geometry and value node, given the representative operands above.
EXPECTED = {
    "cube": "mesh", "cylinder": "mesh", "cone": "mesh", "uv_sphere": "mesh", "ico_sphere": "mesh",
    "grid": "mesh", "circle": "mesh", "line": "mesh", "rectangle": "curve", "curve_circle": "curve",
    "curve_line": "curve", "arc": "curve", "transform": "mesh", "join": "mesh", "switch": "mesh",
    "instance": "instances<mesh>", "realize": "mesh", "extrude": "mesh", "fillet": "curve", "fill": "mesh",
    "curve_to_mesh": "mesh", "boolean": "mesh", "flip_faces": "mesh", "torus": "mesh", "mirror": "mesh",
    "array": "mesh", "merge_by_distance": "mesh", "subdivide_mesh": "mesh", "convex_hull": "mesh",
    "mesh_to_curve": "curve", "prism": "mesh", "combine_xyz": "vector", "separate_xyz": "float", "compare": "bool",
    "logic.and": "bool", "logic.or": "bool", "logic.not": "bool", "map_range": "float", "clamp": "float",
    "lerp": "float", "vector.lerp": "vector", "int": "int",
    "index": "int field", "position": "vector field", "normal": "vector field",
    "set_position": "mesh", "delete": "mesh", "translate_instances": "mesh", "rotate_instances": "mesh",
    "scale_instances": "mesh", "rotation.align_euler": "vector", "align_rotation": "vector",
    "random_value": "float", "random_value.vector": "vector", "random_bool": "bool", "random_int": "int",
    "spiral": "curve", "star": "curve", "quadratic_bezier": "curve", "resample_curve": "curve",
    "trim_curve": "curve", "set_curve_radius": "curve", "curve_to_points": "mesh", "rotation": "vector field",
    "rotation.stored": "vector field",
}  # fmt: skip
SCALAR_VECTOR_RESULTS = {"vector.dot", "vector.length", "vector.distance"}


def expected_type(nd: NodeDef) -> str:
    if nd.name in EXPECTED:
        return EXPECTED[nd.name]
    if nd.name.startswith("math."):
        return "float"
    assert nd.name.startswith("vector."), nd.name
    return "float" if nd.name in SCALAR_VECTOR_RESULTS else "vector"


@pytest.mark.parametrize("nd", table.ALL, ids=[n.name for n in table.ALL])
def test_type_rule(nd: NodeDef):
    operands = [operand_for(i.type, i.name) for i in nd.inputs]
    op = node(nd.name, operands)
    assert str(op.type) == expected_type(nd)


@pytest.mark.parametrize("nd", [n for n in table.ALL if n.int_closed], ids=lambda n: n.name)
def test_int_closed_math_stays_int(nd: NodeDef):
    assert node(nd.name, [param(i.name, INT) for i in nd.inputs]).type == INT
    mixed = [param("a", INT)] + [param(i.name, FLOAT) for i in nd.inputs[1:]]
    assert node(nd.name, mixed).type == (FLOAT if len(nd.inputs) > 1 else INT)


@pytest.mark.parametrize("nd", [n for n in table.ALL if not n.variadic], ids=lambda n: n.name)
def test_verify_rejects_wrong_arity(nd: NodeDef):
    from proc3d.ir.core import Program

    op = Op.make(nd.name, [], {o.name: o.default for o in nd.options}, GEOMETRY)
    prog = Program("p", (), (op,), op)
    assert "PCG061" in [d.code for d in verify.check(prog).items]


def test_geometry_kinds_union_and_realize():
    inst = node("instance", [RECT, CUBE, const((0.0, 0.0, 0.0)), const((1.0, 1.0, 1.0))])
    both = node("join", [inst, RECT])
    assert str(both.type) == "curve|instances<mesh>"
    assert str(node("realize", [both]).type) == "mesh|curve"
    assert parse_type(str(both.type)) == both.type
    assert node("join", []).type == GeometryType(frozenset())


def test_assignability():
    assert assignable(INT, FLOAT) and not assignable(FLOAT, INT) and not assignable(BOOL, FLOAT)
    assert assignable(MESH, GEOMETRY) and not assignable(MESH, CURVE)
    assert assignable(MESH.union(CURVE), CURVE)  # fill(join(mesh, curve)) fills the curve part
    assert assignable(VECTOR, ANY)


# ── through PCG source ───────────────────────────────────────────────────────────────────────


def out_type(src: str) -> str:
    prog = lower(src)
    named = {n: op for op, n in prog.names.items()}
    return str(named["x"].type)


@pytest.mark.parametrize(
    ("expr", "want"),
    [
        ("1 + 2", "int"),
        ("1 + 2.0", "float"),
        ("7 / 2", "float"),
        ("7 % 2", "int"),
        ("(1, 2, 3) * 2", "vector"),
        ("2 * (1, 2, 3)", "vector"),
        ("(1, 2, 3) + 1", "vector"),
        ("-(1, 2, 3)", "vector"),
        ("(1, 2, 3).y", "float"),
        ("abs(-3)", "int"),
        ("abs((1, -2, 3))", "vector"),
        ("min((1, 2, 3), 0.5)", "vector"),
        ("length((3, 4, 0))", "float"),
        ("lerp((0, 0, 0), (1, 1, 1), 0.5)", "vector"),
        ("int(2.7)", "int"),
        ("1 < 2 and not false", "bool"),
        ("switch(true, 1, 2.5)", "float"),
        ("switch(true, cube())", "mesh"),
        ("instance(line(), cube())", "instances<mesh>"),
        ("join(cube(), rectangle())", "mesh|curve"),
        ("cube() |> T(1, 2, 3)", "mesh"),
        ("union(cube(), uv_sphere())", "mesh"),
    ],
)
def test_surface_types(expr: str, want: str):
    assert out_type(f"x = {expr}\nout cube()\n") == want


@pytest.mark.parametrize(
    ("src", "code"),
    [
        ("out fill(cube())", "PCG021"),
        ("out extrude(rectangle())", "PCG021"),
        ("out boolean(cube(), instance(line(), cube()))", "PCG021"),
        ("out cylinder(radius=true)", "PCG020"),
        ("out cylinder(radius=(1, 2, 3))", "PCG020"),
        ("out cube() + 1", "PCG020"),
        ("out cube(size=1 < 2)", "PCG020"),
        ("out switch(1.0, cube())", "PCG020"),
        ("x = switch(true, 1.0)\nout cube(size=x)", "PCG020"),
        ("x = switch(true, 1.0, cube())\nout cube()", "PCG020"),
        ("out cylinder(vertices=3.0)", "PCG024"),
        ("out cube(size=(1, 2, 3) < 1)", "PCG020"),
        ("out cube(size=(1, 2, 3) ** 2)", "PCG020"),
        ("out cube(size=not 1)", "PCG020"),
        ("out 1.5", "PCG042"),
        ("out cube(size=(true, 1, 1))", "PCG020"),
    ],
)
def test_type_errors(src: str, code: str):
    assert code in codes(src + "\n")
