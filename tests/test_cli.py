"""`pcgc` as a user runs it: exit codes, output, files written whole or not at all, start-up cost."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import pytest
from conftest import EXAMPLES, ROOT

PCGC = [sys.executable, "-m", "proc3d.cli"]
TABLE = ROOT / "examples" / "table.pcg"


def run(*args: str, cwd: pathlib.Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*PCGC, *args], capture_output=True, text=True, cwd=cwd, timeout=60)


def test_console_script_is_installed():
    script = pathlib.Path(sys.executable).parent / "pcgc"
    assert script.exists()
    r = subprocess.run([str(script), "--version"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.startswith("pcgc ")


def test_help_is_light():
    # `pcgc --help` imports no parser, numpy or target library: it must start instantly.
    code = (
        "import sys, proc3d.cli\n"
        "proc3d.cli.main(['--help'])\n"
        "heavy = ('lark', 'numpy', 'jinja2', 'bpy', 'pxr', 'trimesh', 'starlette', 'uvicorn', 'playwright',\n"
        "         'ray', 'tqdm', 'torch')\n"
        "heavy = [m for m in heavy if m in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "pcgc check" in r.stdout and "--target" in r.stdout


def test_check_examples_clean():
    r = run("check", *map(str, EXAMPLES))
    assert r.returncode == 0, r.stderr
    assert "warning" not in r.stderr and "ok:" in r.stderr


def test_check_reports_errors_with_exit_1(tmp_path):
    bad = tmp_path / "bad.pcg"
    bad.write_text("legs = cylnder(radius=0.1)\nout legs\n")
    r = run("check", str(bad))
    assert r.returncode == 1
    assert "error[PCG012]: unknown node 'cylnder'" in r.stderr
    assert f"--> {bad}:1:8" in r.stderr and "did you mean 'cylinder'?" in r.stderr
    assert "Traceback" not in r.stderr
    r = run("check", "--format", "json", str(bad))
    assert r.returncode == 1
    (d,) = json.loads(r.stdout)
    assert d["code"] == "PCG012" and d["line"] == 1 and d["col"] == 8


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_params_json_ir_and_fmt_on_every_example(path):
    r = run("params", str(path), "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["program"] == path.stem and doc["params"]
    for p in doc["params"]:
        assert set(p) == {"name", "type", "default", "min", "max", "label", "description", "group", "widget"}
        assert p["type"] in ("float", "int", "bool", "vector")
        if p["type"] == "bool":
            assert p["widget"] == "checkbox" and p["min"] is None
    r = run("ir", str(path))
    assert r.returncode == 0 and r.stdout.startswith("pcg-ir 1\n"), r.stderr
    r = run("fmt", "--check", str(path))
    assert r.returncode == 0, r.stderr


def test_params_table():
    r = run("params", str(TABLE))
    assert r.returncode == 0
    assert r.stdout.splitlines()[0].split() == ["name", "type", "default", "range", "group", "label"]


def test_ir_after_each_pass():
    for p in ("lower", "verify", "fold", "dce", "legalize", "specialize"):
        r = run("ir", str(TABLE), "--after", p)
        assert r.returncode == 0 and r.stdout.startswith("pcg-ir 1"), (p, r.stderr)
    raw = run("ir", str(TABLE), "--after", "lower").stdout
    folded = run("ir", str(TABLE)).stdout
    assert len(folded.splitlines()) <= len(raw.splitlines())
    baked = run("ir", str(TABLE), "--after", "specialize").stdout
    assert "param @" not in baked and "@" not in baked.split("\n", 2)[2]


def test_unknown_target_lists_the_available_ones(tmp_path):
    r = run(str(TABLE), "--target", "blendr", "-o", str(tmp_path / "x"))
    assert r.returncode == 1
    assert "error[PCG300]: unknown target 'blendr'" in r.stderr
    assert "did you mean 'blender'?" in r.stderr
    listed = r.stderr.split("targets: ", 1)[1].split("\n", 1)[0].rstrip(")").split(", ")
    assert {"ir", "gltf", "glb", "obj", "stl", "ply"} <= set(listed) and listed == sorted(listed)
    assert not (tmp_path / "x").exists()
    r = run(str(TABLE), "--target", "help")
    assert r.returncode == 0 and [line.split()[0] for line in r.stdout.splitlines()] == sorted(listed)


def test_compile_writes_whole_file_or_nothing(tmp_path):
    out = tmp_path / "table.pcgir"
    r = run(str(TABLE), "--target", "ir", "-o", str(out), "--set", "legs_on=false")
    assert r.returncode == 0, r.stderr
    good = out.read_text()
    assert good.startswith("pcg-ir 1") and "switch" not in good
    # A bad override fails before anything is written: the previous output survives intact.
    r = run(str(TABLE), "--target", "ir", "-o", str(out), "--set", "legs_on=maybe")
    assert r.returncode == 1 and "PCG051" in r.stderr
    assert out.read_text() == good
    assert sorted(os.listdir(tmp_path)) == ["table.pcgir"]  # no temporary files left behind


def test_set_errors(tmp_path):
    r = run(str(TABLE), "--target", "ir", "--set", "nope=1", "--set", "leg_height=100", "--set", "leg_radius=x")
    assert r.returncode == 1
    assert "PCG050" in r.stderr and "PCG051" in r.stderr and "PCG052" in r.stderr
    assert "3 errors" in r.stderr
    r = run(str(TABLE), "--target", "ir", "--set", "oops")
    assert r.returncode == 1 and "error[PCG051]: --set expects NAME=VALUE, got 'oops'" in r.stderr


@pytest.mark.parametrize(
    ("content", "code"),
    [(b"", "PCG007"), (b"\xff\xfe garbage", "PCG005"), (b"out cube()\x00", "PCG005"), (None, "PCG004")],
)
def test_bad_files(tmp_path, content, code):
    path = tmp_path / "f.pcg"
    if content is not None:
        path.write_bytes(content)
    r = run("check", str(path))
    assert r.returncode == 1 and f"[{code}]" in r.stderr and "Traceback" not in r.stderr


def test_directory_and_huge_file(tmp_path):
    r = run("check", str(tmp_path))
    assert r.returncode == 1 and "[PCG004]" in r.stderr
    huge = tmp_path / "huge.pcg"
    huge.write_bytes(b"# x\n" * (1_200_000))
    r = run("check", str(huge))
    assert r.returncode == 1 and "[PCG006]" in r.stderr


def test_fmt_rewrites_in_place_and_check_mode(tmp_path):
    f = tmp_path / "a.pcg"
    f.write_text("x=cube( size=2 )  # big\nout x\n")
    r = run("fmt", "--check", str(f))
    assert r.returncode == 1 and "would reformat" in r.stderr
    r = run("fmt", "--diff", str(f))
    assert r.returncode == 1 and "+x = cube(size=2)  # big" in r.stdout
    r = run("fmt", str(f))
    assert r.returncode == 0 and f.read_text() == "x = cube(size=2)  # big\nout x\n"
    assert run("fmt", "--check", str(f)).returncode == 0
    r = run("fmt", "--stdout", str(f))
    assert r.stdout == f.read_text()


def test_fmt_refuses_bad_syntax_and_leaves_file(tmp_path):
    f = tmp_path / "a.pcg"
    f.write_text("x = = 1\n")
    r = run("fmt", str(f))
    assert r.returncode == 1 and "PCG001" in r.stderr and f.read_text() == "x = = 1\n"


def test_several_files_one_bad(tmp_path):
    bad = tmp_path / "bad.pcg"
    bad.write_text("out nothing\n")
    r = run("check", str(TABLE), str(bad), str(EXAMPLES[0]))
    assert r.returncode == 1 and r.stderr.count("error[") == 1


def test_output_is_byte_identical_across_processes(tmp_path):
    # Different hash seeds change set and dict-of-str iteration order; the output must not change.
    outs = []
    for seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        for path in EXAMPLES:
            r = subprocess.run(
                [*PCGC, "ir", str(path)], capture_output=True, text=True, env=env, timeout=60, check=True
            )
            outs.append((seed, path.name, r.stdout))
    first = {name: text for seed, name, text in outs if seed == "1"}
    second = {name: text for seed, name, text in outs if seed == "2"}
    assert first == second


def test_an_output_extension_picks_the_form_through_the_target_table():
    # Writers of other forms live with their target (usd's .usdc/.usdz, gltf's .glb), not in the CLI;
    # the CLI and the editor's export both read them from there.
    from proc3d import backends

    assert backends.for_output("gltf", "out/chair.GLB") == "glb" and backends.for_output("gltf", "x.gltf") == "gltf"
    usd = backends.get("usd")
    assert usd is not None and backends.writer_for(usd, "a.b/x.usdz") is not None
    assert backends.writer_for(usd, "x.usda") is None and backends.writer_for(usd, None) is None
    forms = {form: (target, ext) for form, target, ext, _ in backends.output_forms()}
    assert forms["usdz"] == ("usd", ".usdz") and forms["usdc"] == ("usd", ".usdc") and forms["stl"] == ("stl", ".stl")
