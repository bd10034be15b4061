"""The target contract (proc3d/backends): supports() and the one check that turns a refusal into
PCG340 at the refused node, the unsupported level (error, warn, ignore), the generator's dispatch
by node, writers by extension, and a third-party target found through its entry point."""

from __future__ import annotations

import json
import pathlib
import textwrap

import pytest

import proc3d
from proc3d import backends
from proc3d.backends.generator import Generator
from proc3d.backends.support import baked_mesh, check
from proc3d.diagnostics import PCGError
from proc3d.driver import check_source
from proc3d.ir.core import Op

# A third-party target, as a package would ship it: it refuses cylinders and holds baked meshes.
PLUGIN = """
import json
from proc3d.backends import Reason, Target
from proc3d.backends.support import baked_mesh


def supports(op):
    if op.name == "cylinder":
        return Reason("a boxes-only format has no round things", "use a cube")
    return None


def emit(program):
    out = []
    for op in program.live():
        if op.name == "baked":
            vertices, faces = baked_mesh(op)
            out.append({"baked": op.attr("node"), "vertices": len(vertices), "faces": len(faces)})
        elif op.name not in ("const", "param", "empty"):
            out.append({"node": op.name})
    return json.dumps(out)


TARGET = Target(
    name="boxes",
    description="a third-party target (tests)",
    extension=".json",
    baked=False,
    native=frozenset(),
    emit=emit,
    supports=supports,
    holds_baked=True,
)
"""


def distribution(folder: pathlib.Path, monkeypatch: pytest.MonkeyPatch, name: str, entry: str) -> None:
    """An installed distribution (a .dist-info on sys.path) registering `entry` in proc3d.targets."""
    info = folder / f"{name}-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n", encoding="utf-8")
    (info / "entry_points.txt").write_text(f"[proc3d.targets]\n{entry}\n", encoding="utf-8")
    monkeypatch.syspath_prepend(str(folder))


@pytest.fixture
def plugin(tmp_path: pathlib.Path, monkeypatch: pytest.MonkeyPatch) -> str:
    """The target `boxes`, as a third-party package ships it."""
    (tmp_path / "boxes_target.py").write_text(PLUGIN, encoding="utf-8")
    distribution(tmp_path, monkeypatch, "boxes_target", "boxes = boxes_target:TARGET")
    return "boxes"


def test_a_third_party_target_is_found_through_its_entry_point_and_compiled_to(plugin):
    assert plugin in backends.available() and "blender" in backends.available()
    target = backends.get(plugin)
    assert target is not None and target.name == "boxes"
    out = json.loads(proc3d.compile("out cube() |> T(0, 0, 1)\n", plugin))
    assert out == [{"node": "cube"}, {"node": "transform"}]


def test_a_plugin_cannot_shadow_a_built_in_target(tmp_path, monkeypatch):
    distribution(tmp_path, monkeypatch, "evil", "blender = nowhere:TARGET")
    blender = backends.get("blender")
    assert blender is not None and blender.description.startswith("Blender Python")


def test_a_broken_plugin_is_a_diagnostic(tmp_path, monkeypatch):
    distribution(tmp_path, monkeypatch, "broken", "broken = no_such_module:TARGET")
    with pytest.raises(PCGError) as err:
        proc3d.compile("out cube()\n", "broken")
    [d] = err.value.diagnostics
    assert d.code == "PCG300" and "target 'broken' (no_such_module:TARGET) does not load" in d.message


def test_a_refusal_is_one_pcg340_naming_node_and_target_at_the_node_itself(plugin):
    text = "box = cube()\nround = cylinder(radius=0.5)\nout join(box, round)\n"
    with pytest.raises(PCGError) as err:
        proc3d.compile(text, plugin)
    [d] = err.value.diagnostics
    assert d.code == "PCG340" and d.severity == "error"
    assert d.message == "target boxes cannot express 'cylinder': a boxes-only format has no round things"
    assert d.help == "use a cube"
    assert d.span is not None and (d.span.line, d.span.col) == (2, 9)  # the cylinder, not the join


def test_warn_bakes_a_node_whose_inputs_are_constant(plugin):
    text = "round = cylinder(radius=0.5, vertices=8)\nout join(cube(), round |> T(0, 0, 2))\n"
    program, out = proc3d.driver.compile_program(proc3d.diagnostics.Source(text, "x.pcg"), plugin, unsupported="warn")
    nodes = json.loads(out)
    assert {"baked": "cylinder", "vertices": 16, "faces": 10} in nodes  # 8 sides, 2 caps
    assert {"node": "transform"} in nodes and {"node": "join"} in nodes  # the rest stays parametric
    [w] = program.warnings
    assert w.code == "PCG340" and w.severity == "warning"
    assert "cannot express 'cylinder'" in w.message and "baked into a mesh at its constant inputs" in w.message
    assert w.span is not None and w.span.line == 1


def test_ignore_bakes_silently(plugin):
    program, out = proc3d.driver.compile_program(
        proc3d.diagnostics.Source("out cylinder(vertices=6)\n", "x.pcg"), plugin, unsupported="ignore"
    )
    assert json.loads(out) == [{"baked": "cylinder", "vertices": 12, "faces": 8}] and program.warnings == ()


@pytest.mark.parametrize("level", ["warn", "ignore"])
def test_baking_a_node_that_depends_on_a_parameter_stays_an_error(plugin, level):
    text = "in r = 1.0 [0.5, 2]\nout cylinder(radius=r) |> T(0, 0, 1)\n"
    with pytest.raises(PCGError) as err:
        proc3d.compile(text, plugin, unsupported=level)
    [d] = err.value.diagnostics
    assert d.code == "PCG340" and d.span is not None and d.span.line == 2
    assert d.message == (
        "target boxes cannot express 'cylinder': a boxes-only format has no round things; "
        "it depends on parameter 'r', and baking it would freeze its slider"
    )


def test_baked_mesh_matches_the_reference_evaluator(plugin):
    # The baked op holds the evaluator's own vertices: the check gives the target what it computes.
    from proc3d.geometry.evaluate import evaluate

    program = check_source(proc3d.diagnostics.Source("out cylinder(vertices=5, depth=3)\n", "x.pcg"))
    target = backends.get(plugin)
    assert target is not None
    baked = check(target, program, "ignore").output
    vertices, faces = baked_mesh(baked)
    mesh = evaluate(program)
    assert vertices == [tuple(v) for v in mesh.vertices.tolist()]
    assert faces == [f.tolist() for f in mesh.faces]


def test_a_target_that_cannot_hold_a_baked_mesh_says_so():
    from proc3d.backends import Reason
    from proc3d.backends.support import Expresses

    program = check_source(proc3d.diagnostics.Source("out cube()\n", "x.pcg"))
    strict = Expresses("strict", lambda op: Reason("no cubes here") if op.name == "cube" else None)
    with pytest.raises(PCGError) as err:
        check(strict, program, "warn")
    assert [d.message for d in err.value.diagnostics] == [
        "target strict cannot express 'cube': no cubes here; target strict cannot hold a baked mesh either"
    ]


def test_the_cli_takes_the_unsupported_level(plugin, tmp_path, capsys):
    from proc3d.cli import main

    src = tmp_path / "x.pcg"
    src.write_text("out cylinder(vertices=4)\n", encoding="utf-8")
    assert main([str(src), "--target", plugin]) == 1
    assert "error[PCG340]: target boxes cannot express 'cylinder'" in capsys.readouterr().err
    assert main([str(src), "--target", plugin, "--unsupported", "warn", "-o", str(tmp_path / "x.json")]) == 0
    assert "warning[PCG340]" in capsys.readouterr().err
    assert json.loads((tmp_path / "x.json").read_text()) == [{"baked": "cylinder", "vertices": 8, "faces": 6}]
    with pytest.raises(SystemExit):
        main([str(src), "--target", plugin, "--unsupported", "drop"])


def test_writers_by_extension_live_with_their_target():
    blender = backends.get("blender")
    assert blender is not None and backends.writer_for(blender, "out/chair.BLEND") is not None
    forms = {form: (target, ext) for form, target, ext, _ in backends.output_forms()}
    assert forms["blend"] == ("blender", ".blend")


def test_generator_dispatches_by_node_and_defaults_the_rest():
    class Names(Generator[str]):
        def default(self, op: Op) -> str:
            return op.name

        def node_cube(self, op: Op) -> str:
            return "box"

        def node_vector_add(self, op: Op) -> str:
            return "plus"

    program = check_source(
        proc3d.diagnostics.Source(
            textwrap.dedent("""\
            in x = 1.0 [0, 2]
            out transform(cube(), translation=(x, 0, 0) + (0, 0, x))
        """),
            "x.pcg",
        )
    )
    got = list(Names(program).run().values())
    assert "box" in got and "cube" not in got and "transform" in got and "param" in got
    assert any(op.name == "vector.add" for op in program.body) and "plus" in got and "vector.add" not in got


@pytest.mark.parametrize("name", ["obj", "gltf", "usd"])
def test_a_node_the_evaluator_cannot_compute_is_the_mesh_targets_pcg340(name, monkeypatch):
    # The mesh targets support what the reference evaluator computes: a node without a kernel is
    # refused by the same check, at the node, before the evaluator runs (not PCG400 from inside it).
    from proc3d.geometry.kernels import KERNELS

    monkeypatch.delitem(KERNELS, "uv_sphere")
    with pytest.raises(PCGError) as err:
        proc3d.compile("a = cube()\nb = uv_sphere()\nout join(a, b)\n", name)
    [d] = err.value.diagnostics
    assert d.code == "PCG340" and d.span is not None and (d.span.line, d.span.col) == (2, 5)
    assert d.message == f"target {name} cannot express 'uv_sphere': the reference evaluator cannot compute it"


def test_a_refused_node_inside_a_baked_one_is_baked_with_it(plugin):
    # boxes refuses cylinders; this one the transform around one too: only the outer node is baked.
    import dataclasses

    from proc3d.backends import Reason

    boxes = backends.get(plugin)
    assert boxes is not None

    def strict(op: Op) -> Reason | None:
        return Reason("no moves") if op.name == "transform" else boxes.supports(op)

    target = dataclasses.replace(boxes, supports=strict)
    text = "c = cylinder(vertices=4)\nmoved = c |> T(0, 0, 1)\nout join(moved, cube())\n"
    program = check_source(proc3d.diagnostics.Source(text, "x.pcg"))
    with pytest.raises(PCGError) as err:
        check(target, program, "error")
    assert [d.span.line for d in err.value.diagnostics if d.span] == [1, 2]  # both, in program order
    baked = check(target, program, "warn")
    assert [op.attr("node") for op in baked.body if op.name == "baked"] == ["transform"]
    assert [w.span.line for w in baked.warnings if w.span] == [2]


def test_a_refusal_that_depends_on_the_use_comes_from_supports_in():
    # A grid is fine as points to instance on, but not as a part: only the program can tell.
    from proc3d.backends import Reason
    from proc3d.backends.support import Expresses

    def parts_are_not_grids(program):
        return {
            o: Reason("a grid is a flat surface")
            for op in program.live()
            if op.name == "join"
            for o in op.operands
            if o.name == "grid"
        }

    contract = Expresses("solids", lambda op: None, parts_are_not_grids)
    ok = check_source(proc3d.diagnostics.Source("out instance(grid(), cube(size=0.1))\n", "x.pcg"))
    assert check(contract, ok) is ok
    bad = check_source(proc3d.diagnostics.Source("g = grid()\nout join(cube(), g)\n", "x.pcg"))
    with pytest.raises(PCGError) as err:
        check(contract, bad)
    [d] = err.value.diagnostics
    assert d.message == "target solids cannot express 'grid': a grid is a flat surface" and d.span.line == 1
