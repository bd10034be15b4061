"""Targets blender and infinigen, run for real: the emitted code in Blender 5.0 and 4.2, and the
Infinigen code with the real infinigen 1.15.5 on bpy 4.2.0.

Every example is compiled, its script run by a Blender process (one per environment and target,
for the whole batch), the modifier evaluated at the defaults, then with each parameter changed in
turn through the modifier (`mod[identifier] = value`, `obj.update_tag()`): that proves the sliders
work, not only the defaults. Each mesh is compared with the reference evaluator (meshcompare.py).
"""

from __future__ import annotations

import json
import pathlib

import pytest
from conftest import EXAMPLES, ROOT, load_results, run_blender
from meshcompare import assert_same

from proc3d.backends.blender_graph import blender_graph
from proc3d.diagnostics import Diagnostics, Source
from proc3d.driver import check_source, compile_program
from proc3d.geometry.evaluate import evaluate
from proc3d.ir.core import Program, Value
from proc3d.ir.passes import specialize

PROGRAMS = [(p.stem, check_source(Source(p.read_text(), str(p)))) for p in EXAMPLES]


def one_at_a_time(prog: Program) -> list[dict[str, Value]]:
    """Defaults, then each parameter moved on its own (bools flipped, numbers toward a bound)."""
    settings: list[dict[str, Value]] = [{}]
    for p in prog.params:
        if p.type.name == "bool":
            settings.append({p.name: not p.default})
        elif p.type.name == "vector":
            assert isinstance(p.default, tuple)
            settings.append({p.name: tuple(c * 1.25 + 0.05 for c in p.default)})
        elif p.min is not None and p.max is not None:
            assert isinstance(p.default, int | float)
            target = p.max if p.default != p.max else p.min
            value = p.default + (target - p.default) * 0.5
            settings.append({p.name: round(value) if p.type.name == "int" else value})
    return settings


def _run(tmp: pathlib.Path, python: str, target: str) -> dict[tuple[int, int], object]:
    jobs = []
    for name, prog in PROGRAMS:
        _, code = compile_program(prog.source or Source("", name), target)
        path = tmp / f"{name}_{target}.py"
        path.write_text(str(code))
        jobs.append({"script": str(path), "kind": target, "settings": one_at_a_time(prog)})
    (tmp / "jobs.json").write_text(json.dumps(jobs))
    run_blender(python, ["--scripts", str(tmp / "jobs.json"), str(tmp / "out")])
    return load_results(tmp / "out", [len(j["settings"]) for j in jobs])


@pytest.fixture(scope="module")
def blender5(tmp_path_factory: pytest.TempPathFactory, blender_python: str) -> dict[tuple[int, int], object]:
    return _run(tmp_path_factory.mktemp("blender5"), blender_python, "blender")


@pytest.fixture(scope="module")
def blender42(tmp_path_factory: pytest.TempPathFactory, infinigen_python: str) -> dict[tuple[int, int], object]:
    return _run(tmp_path_factory.mktemp("blender42"), infinigen_python, "blender")


@pytest.fixture(scope="module")
def infinigen(tmp_path_factory: pytest.TempPathFactory, infinigen_python: str) -> dict[tuple[int, int], object]:
    return _run(tmp_path_factory.mktemp("infinigen"), infinigen_python, "infinigen")


def _check(results: dict[tuple[int, int], object], index: int, label: str) -> None:
    name, prog = PROGRAMS[index]
    for j, setting in enumerate(one_at_a_time(prog)):
        theirs = results[(index, j)]
        assert not isinstance(theirs, str), f"{label} failed on {name}:\n{theirs}"
        assert isinstance(theirs, dict)
        values = specialize.check_values(prog, setting, Diagnostics())
        where = f"{label}: {name} at {setting or 'defaults'}"
        assert_same(prog, evaluate(prog, values), theirs, where, blender42=label != "Blender 5.0")


IDS = [name for name, _ in PROGRAMS]


@pytest.mark.parametrize("index", range(len(PROGRAMS)), ids=IDS)
def test_blender_script_in_blender_5(index: int, blender5):
    _check(blender5, index, "Blender 5.0")


@pytest.mark.parametrize("index", range(len(PROGRAMS)), ids=IDS)
def test_blender_script_in_blender_4_2(index: int, blender42):
    _check(blender42, index, "Blender 4.2")


@pytest.mark.parametrize("index", range(len(PROGRAMS)), ids=IDS)
def test_infinigen_code_with_real_infinigen(index: int, infinigen):
    _check(infinigen, index, "Infinigen 1.15.5")


# ── safety, layout, versions ─────────────────────────────────────────────────────────────────

HOSTILE = (
    "# hostile names: none of this may run\n"
    'in import = 1.0 [0, 2] "\\"); open(\\"PWNED\\", \\"w\\") #"'
    ' "\\"\\"\\"\\nopen(\\"PWNED\\", \\"w\\")\\n" @__import__\n'
    "in exec = true \"'''); open('PWNED','w') #\"\n"
    "in Geometry = 1.0 [0.5, 2]\n"  # the name of the group's own geometry socket (infinigen renames it)
    "__builtins__ = cube(size=import * Geometry) |> T(0, 0, 1)\n"
    "lambda = switch(exec, __builtins__)\n"
    "out lambda\n"
)


@pytest.mark.parametrize("target", ["blender", "infinigen"])
def test_hostile_names_only_build_the_graph(tmp_path, target, blender_python, infinigen_python):
    prog = check_source(Source(HOSTILE, "hostile.pcg"))
    _, code = compile_program(Source(HOSTILE, "hostile.pcg"), target)
    compile(str(code), "hostile.py", "exec")  # valid Python
    script = tmp_path / "hostile.py"
    script.write_text(str(code))
    jobs = [{"script": str(script), "kind": target, "settings": [{}, {"exec": False}]}]
    (tmp_path / "jobs.json").write_text(json.dumps(jobs))
    work = tmp_path / "cwd"
    work.mkdir()
    python = blender_python if target == "blender" else infinigen_python
    import subprocess

    run = subprocess.run(
        [
            python,
            str(ROOT / "proc3d" / "blender_runner.py"),
            "--scripts",
            str(tmp_path / "jobs.json"),
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        cwd=work,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert not (work / "PWNED").exists() and not (tmp_path / "PWNED").exists()
    results = load_results(tmp_path / "out", [2])
    for j, setting in enumerate([{}, {"exec": False}]):
        theirs = results[(0, j)]
        assert isinstance(theirs, dict), theirs
        ours = evaluate(prog, specialize.check_values(prog, setting, Diagnostics()))
        assert_same(prog, ours, theirs, target, blender42=target == "infinigen")


def test_layout_has_no_overlapping_nodes():
    for name, prog in PROGRAMS:
        boxes = [(n["location"], n["size"]) for n in blender_graph(prog)["nodes"]]
        for i, ((x1, y1), (w1, h1)) in enumerate(boxes):
            for (x2, y2), (w2, h2) in boxes[i + 1 :]:
                apart = x1 + w1 <= x2 or x2 + w2 <= x1 or y1 - h1 >= y2 or y2 - h2 >= y1
                assert apart, f"{name}: nodes at {(x1, y1)} and {(x2, y2)} overlap"


def test_scripts_are_deterministic_and_label_parts():
    for target in ("blender", "infinigen"):
        path = ROOT / "examples" / "table.pcg"
        a = compile_program(Source(path.read_text(), str(path)), target)[1]
        b = compile_program(Source(path.read_text(), str(path)), target)[1]
        assert a == b
        assert "'corners'" in str(a) and "'legs'" in str(a)  # nodes carry the PCG names
    code = str(compile_program(Source((ROOT / "examples" / "table.pcg").read_text(), "table.pcg"), "blender")[1])
    assert "add_input(group, 'leg_height', 'NodeSocketFloat', 0.72, 0.2, 1.5," in code
    assert "add_input(group, 'legs_on', 'NodeSocketBool', True, None, None," in code


VERSION_PROBE = """
import sys, json
sys.path.insert(0, {support!r})
import bpy, blender_support as bs
report = {{"version": list(bpy.app.version), "missing": []}}
table = json.loads({table!r})
group = bpy.data.node_groups.new("probe", "GeometryNodeTree")
for idname, sockets in table:
    node = group.nodes.new(idname)
    names = {{s.identifier for s in node.inputs}} | {{s.name for s in node.inputs}}
    for s in sockets:
        if isinstance(s, str) and s not in names:
            report["missing"].append([idname, s])
try:
    bs.require_version((99, 0, 0))
except SystemExit as e:
    report["refusal"] = str(e)
try:
    bs.new_node(group, "GeometryNodeNoSuchNode", "legs", (0.0, 0.0))
except SystemExit as e:
    report["missing_node"] = str(e)
try:
    bs.set_input(group.nodes.new("GeometryNodeMeshCube"), "Radius", 1.0)
except SystemExit as e:
    report["missing_socket"] = str(e)
print(json.dumps(report))
"""


@pytest.mark.parametrize("env", ["blender_python", "infinigen_python"])
def test_node_table_exists_in_each_blender(env, request):
    import subprocess

    from proc3d.ir.table import ALL

    python = request.getfixturevalue(env)
    table = [
        (n.blender.idname, [i.socket for i in n.inputs if i.socket is not None] + [s for s, _ in n.blender.fixed])
        for n in ALL
        if n.blender is not None
    ]
    code = VERSION_PROBE.format(support=str(ROOT / "proc3d"), table=json.dumps(table))
    out = subprocess.run([python, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    report = json.loads(out.stdout.strip().splitlines()[-1])
    # Menu sockets (5.0) and hidden sockets aside, every socket the table names exists.
    assert report["missing"] == [], report
    assert "needs Blender 99.0.0 or newer" in report["refusal"]
    version = ".".join(str(v) for v in report["version"])
    # At run time, one readable line naming the node (and its PCG name) and the Blender version.
    assert report["missing_node"] == f"pcgc: Blender {version} has no node GeometryNodeNoSuchNode (needed for 'legs')"
    assert report["missing_socket"].startswith(f"pcgc: in Blender {version}, node GeometryNodeMeshCube")


def test_infinigen_nodes_enum_mapping_is_real(infinigen_python):
    import subprocess

    from proc3d.backends.infinigen import NODES_ENUM

    code = (
        "import json\nfrom infinigen.core.nodes.node_wrangler import Nodes\n"
        f"m = json.loads({json.dumps(json.dumps(NODES_ENUM))})\n"
        "print(json.dumps({k: getattr(Nodes, v, None) for k, v in m.items()}))\n"
    )
    out = subprocess.run([infinigen_python, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    found = json.loads(out.stdout.strip().splitlines()[-1])
    assert found == {k: k for k in NODES_ENUM}


def test_blend_file_and_running_twice(tmp_path, blender_python):
    import subprocess
    import sys

    script, blend = tmp_path / "table.py", tmp_path / "table.blend"
    cmd = [sys.executable, "-m", "proc3d.cli", str(ROOT / "examples" / "table.pcg"), "--target", "blender"]
    r = subprocess.run([*cmd, "-o", str(script), "--blend", str(blend)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    probe = (
        "import bpy, runpy\n"
        f"bpy.ops.wm.open_mainfile(filepath={str(blend)!r})\n"
        "for _ in range(2):\n"  # running the script again in the same file replaces, never duplicates
        f"    runpy.run_path({str(script)!r}, run_name='__main__')\n"
        "groups = [g.name for g in bpy.data.node_groups]\n"
        "objs = [o.name for o in bpy.data.objects]\n"
        "o = bpy.data.objects['table']\n"
        "ev = o.evaluated_get(bpy.context.evaluated_depsgraph_get())\n"
        "print(groups, objs, len(ev.to_mesh().vertices))\n"
    )
    out = subprocess.run([blender_python, "-c", probe], capture_output=True, text=True, timeout=600, check=True)
    assert out.stdout.strip().splitlines()[-1] == "['table'] ['table'] 424"


# ── the .blend writer ────────────────────────────────────────────────────────────────────────


def test_dash_o_blend_writes_a_blend_with_the_object_and_its_modifier(tmp_path, blender_python):
    # `-o x.blend` is the blender target's writer (backends/blender.py), not the CLI's: the script
    # runs in Blender and the file is saved whole. Opened again, it holds the object, its Geometry
    # Nodes modifier with the program's group, and the parameters as the modifier's inputs.
    import os
    import subprocess
    import sys

    out = tmp_path / "table.blend"
    env = {**os.environ, "PROC3D_BLENDER_PYTHON": blender_python}
    table = ROOT / "examples" / "table.pcg"
    run = subprocess.run(
        [sys.executable, "-m", "proc3d.cli", str(table), "--target", "blender", "-o", str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert out.stat().st_size > 0 and [p.name for p in tmp_path.iterdir()] == ["table.blend"]
    probe = (
        "import bpy, json, sys\n"
        "bpy.ops.wm.open_mainfile(filepath=sys.argv[1])\n"
        "obj = bpy.data.objects['table']\n"
        "mod = obj.modifiers['PCG']\n"
        "group = mod.node_group\n"
        "inputs = [i.name for i in group.interface.items_tree if getattr(i, 'in_out', '') == 'INPUT']\n"
        "mesh = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).to_mesh()\n"
        "print(json.dumps({'type': mod.type, 'group': group.name, 'inputs': inputs, 'verts': len(mesh.vertices)}))\n"
    )
    seen = subprocess.run(
        [blender_python, "-c", probe, str(out)], capture_output=True, text=True, timeout=600, check=True
    )
    found = json.loads(seen.stdout.strip().splitlines()[-1])
    prog = check_source(Source(table.read_text(), str(table)))
    assert found["type"] == "NODES" and found["group"] == "table"
    assert [p.name for p in prog.params] == [i for i in found["inputs"] if i != "Geometry"]
    assert found["verts"] == len(evaluate(prog).vertices)
