"""A core install (lark, jinja2, numpy): every target and command that needs an extra says which one.

Each case runs the real `pcgc` in a subprocess where the extras' libraries cannot be found: a
sitecustomize.py put first on PYTHONPATH wraps every meta-path finder so that none finds them. (A
finder that raises instead would differ from a missing distribution: trimesh probes for manifold3d
with importlib.util.find_spec, which must return None, not raise.)
"""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import tomllib

import pytest
from conftest import ROOT

from proc3d import backends
from proc3d.optional import CODES, EXTRAS

EXAMPLE = ROOT / "examples" / "bed.pcg"  # no boolean: needs nothing optional for the text targets
BOOLEAN = "in wall = 0.1 [0.05, 0.3]\nbin = difference(cube(size=1), cube(size=1 - wall))\nout bin\n"
EVERY_EXTRA = ",".join(EXTRAS)
DEAD_SERVER = "http://127.0.0.1:9/v1"  # never reached: the libraries are checked first

BLOCKER = """\
import os, sys

_BLOCKED = set(filter(None, os.environ.get("PROC3D_TEST_BLOCK", "").split(",")))


class _Hidden:
    # Wraps each finder: a blocked name is found by none of them, so `import` raises
    # ModuleNotFoundError and importlib.util.find_spec returns None, as for an absent distribution.
    def __init__(self, inner):
        self.inner = inner

    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in _BLOCKED:
            return None
        return self.inner.find_spec(name, path, target)

    def __getattr__(self, attr):
        return getattr(self.inner, attr)


sys.meta_path[:] = [_Hidden(f) for f in sys.meta_path]
"""

# target -> (library, extra) it needs; None: it needs nothing optional.
NEEDS: dict[str, tuple[str, str] | None] = {
    "gltf": ("pygltflib", "mesh"),
    "glb": ("pygltflib", "mesh"),
    "obj": ("trimesh", "mesh"),
    "stl": ("trimesh", "mesh"),
    "ply": ("trimesh", "mesh"),
    "ir": None,
    "blender": None,
    "infinigen": None,
    "openscad": None,
    "usd": None,  # .usda: text, written without pxr
}


@pytest.fixture(scope="module")
def blocker(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    folder = tmp_path_factory.mktemp("blocker")
    (folder / "sitecustomize.py").write_text(BLOCKER)
    return folder


def run(blocker: pathlib.Path, block: str, *args: str, cwd: pathlib.Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": f"{blocker}{os.pathsep}{ROOT}", "PROC3D_TEST_BLOCK": block}
    return subprocess.run(
        [sys.executable, "-m", "proc3d.cli", *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=300
    )


def assert_refused(r: subprocess.CompletedProcess[str], code: str, library: str, extra: str, folder: pathlib.Path):
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr, r.stderr
    assert f"error[{code}]" in r.stderr and f"needs {library}" in r.stderr, r.stderr
    assert f"pip install 'proc3d[{extra}]'" in r.stderr, r.stderr
    assert not [p.name for p in folder.iterdir() if p.name.startswith(("out", ".pcgc-"))]  # nothing written


def test_the_block_works(blocker, tmp_path):
    # Without this, a library imported under a try/except elsewhere could make the suite vacuous.
    env = {**os.environ, "PYTHONPATH": f"{blocker}{os.pathsep}{ROOT}", "PROC3D_TEST_BLOCK": EVERY_EXTRA}
    for module in [*EXTRAS, "pxr.Sdf", "matplotlib.pyplot"]:
        probe = [sys.executable, "-c", f"import {module}"]
        r = subprocess.run(probe, capture_output=True, text=True, env=env, cwd=ROOT)
        assert r.returncode == 1 and "ModuleNotFoundError" in r.stderr, module


def test_every_target_is_covered():
    assert sorted(NEEDS) == backends.available()


@pytest.mark.parametrize("target", sorted(NEEDS))
def test_every_target_without_the_extras(blocker, tmp_path, target):
    out = tmp_path / f"out.{target}"
    r = run(blocker, EVERY_EXTRA, str(EXAMPLE), "--target", target, "-o", str(out), cwd=tmp_path)
    need = NEEDS[target]
    if need is None:
        assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
        assert out.stat().st_size > 0
    else:
        library, extra = need
        assert_refused(r, CODES[extra], library, extra, tmp_path)
        assert f"the {target} target needs {library}" in r.stderr


@pytest.mark.parametrize("ext", ["usdc", "usdz"])
def test_usd_binary_keeps_pcg330(blocker, tmp_path, ext):
    r = run(blocker, EVERY_EXTRA, str(EXAMPLE), "--target", "usd", "-o", str(tmp_path / f"out.{ext}"), cwd=tmp_path)
    assert_refused(r, "PCG330", "usd-core", "usd", tmp_path)
    assert "or write .usda" in r.stderr


@pytest.mark.parametrize("target", ["usd", "stl"])
def test_a_boolean_points_at_its_node(blocker, tmp_path, target):
    # The usd target evaluates non-native geometry; the mesh targets evaluate everything. With
    # trimesh there (only manifold3d blocked), the stl target reaches the boolean node too.
    program = tmp_path / "bin.pcg"
    program.write_text(BOOLEAN)
    r = run(blocker, "manifold3d", str(program), "--target", target, "-o", str(tmp_path / "out.x"), cwd=tmp_path)
    assert_refused(r, "PCG331", "manifold3d", "mesh", tmp_path)
    assert f"{program}:2:7" in r.stderr and "a boolean in the reference evaluator needs manifold3d" in r.stderr


def test_the_api_evaluator_too(blocker, tmp_path):
    program = tmp_path / "bin.pcg"
    program.write_text(BOOLEAN)
    script = (
        "import proc3d\n"
        f"model = proc3d.load({str(program)!r})\n"
        "try:\n    model.mesh()\n"
        "except proc3d.PCGError as err:\n    print(err.to_dicts()[0])\n"
    )
    env = {**os.environ, "PYTHONPATH": f"{blocker}{os.pathsep}{ROOT}", "PROC3D_TEST_BLOCK": EVERY_EXTRA}
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "'code': 'PCG331'" in r.stdout and "'line': 2" in r.stdout and "proc3d[mesh]" in r.stdout


def test_extract_of_a_mesh_file(blocker, tmp_path):
    glb = tmp_path / "chair.glb"
    made = subprocess.run(
        [sys.executable, "-m", "proc3d.cli", str(EXAMPLE), "--target", "glb", "-o", str(glb)],
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert made.returncode == 0, made.stderr
    r = run(blocker, EVERY_EXTRA, "extract", str(glb), "-o", str(tmp_path / "out.pcg"), cwd=tmp_path)
    assert_refused(r, "PCG331", "trimesh", "mesh", tmp_path)
    assert "reading chair.glb needs trimesh" in r.stderr


@pytest.mark.parametrize(
    ("block", "args", "library", "extra"),
    [
        (EVERY_EXTRA, ["generate", "a chair", "-o", "out.pcg"], "openai", "llm"),
        ("bm25s", ["generate", "a chair", "-o", "out.pcg"], "bm25s", "llm"),
        (EVERY_EXTRA, ["edit", "{program}", "make it taller", "-o", "out.pcg"], "openai", "llm"),
        (EVERY_EXTRA, ["eval-llm", "{prompts}", "--out", "out"], "openai", "llm"),
        ("matplotlib", ["eval-llm", "{prompts}", "--out", "out"], "matplotlib", "llm"),
        ("trimesh", ["eval-llm", "{prompts}", "--out", "out"], "trimesh", "mesh"),  # the Chamfer distance
    ],
)
def test_llm_commands_check_before_starting(blocker, tmp_path, block, args, library, extra):
    program = tmp_path / "chair.pcg"
    program.write_text("in h = 1.0 [0.5, 2]\nout cylinder(depth=h)\n")
    prompts = tmp_path / "prompts.txt"
    prompts.write_text("a chair\n")
    argv = [a.format(program=program, prompts=prompts) for a in args]
    r = run(blocker, block, *argv, "--base-url", DEAD_SERVER, cwd=tmp_path)
    assert_refused(r, CODES[extra], library, extra, tmp_path)
    assert f"pcgc {argv[0]} needs {library}" in r.stderr
    assert "PCG600" not in r.stderr  # refused before any connection was tried


@pytest.mark.parametrize("library", ["starlette", "uvicorn", "websockets"])
def test_serve_checks_its_libraries_before_listening(blocker, tmp_path, library):
    (tmp_path / "table.pcg").write_text("out cube()\n")
    r = run(blocker, library, "serve", str(tmp_path / "table.pcg"), "--port", "0", cwd=tmp_path)
    assert_refused(r, "PCG334", library, "serve", tmp_path)
    assert "http://" not in r.stderr  # refused before a URL was printed


def test_an_installed_library_whose_dependency_is_missing(blocker, tmp_path):
    # pygltflib is there, but dataclasses_json (which it imports) is not: PCG333 with the reason.
    out = tmp_path / "out.gltf"
    r = run(blocker, "dataclasses_json", str(EXAMPLE), "--target", "gltf", "-o", str(out), cwd=tmp_path)
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert "error[PCG333]: the gltf target needs pygltflib, which is installed but does not import" in r.stderr
    assert "No module named 'dataclasses_json'" in r.stderr and "pip install --force-reinstall pygltflib" in r.stderr
    assert not out.exists()


def test_the_table_matches_pyproject():
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    for module, (dist, extra) in EXTRAS.items():
        pinned = [req.split("==")[0] for req in extras[extra]]
        assert dist in pinned, (module, dist, extra)
    assert set(CODES) == {extra for _, extra in EXTRAS.values()} == set(extras) - {"dev"}
