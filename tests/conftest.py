"""Shared helpers for the test suite."""

from __future__ import annotations

import os
import pathlib

import pytest
from hypothesis import settings

from proc3d.diagnostics import PCGError, Source
from proc3d.driver import check_source, lower_source
from proc3d.ir.core import Program, Value

# No hypothesis deadline anywhere: speed is measured by the benchmarks, never asserted, and a fresh
# CI machine busy with its own set-up once took 282 ms for a 2 ms example.
settings.register_profile("proc3d", deadline=None)
settings.load_profile("proc3d")

ROOT = pathlib.Path(__file__).resolve().parent.parent

# make test runs two workers on the two cores (pytest -n 2). llama.cpp's threads spin while they
# wait for each other, so an embedded server with a thread a core is slower beside the other
# worker's work than with one (8x beside a training run, docs/benchmarks.md): each worker's get one.
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("PCGC_LLM_THREADS", "1")
EXAMPLES = sorted((ROOT / "examples").glob("*.pcg"))


def default_signals() -> None:
    """Start pcgc as a terminal starts a command, with SIGINT and SIGTERM at their defaults. A suite
    run as a background job (`make test &`, nohup) inherits SIGINT *ignored*, and pcgc then rightly
    keeps ignoring it, as every Unix program does: that made the SIGINT test hang outside a terminal."""
    import signal

    for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(signum, signal.SIG_DFL)


def check(text: str) -> Program:
    return check_source(Source(text, "test.pcg"))


def lower(text: str) -> Program:
    return lower_source(Source(text, "test.pcg"))


def codes(text: str) -> list[str]:
    """The diagnostic codes a program raises (errors), or its warnings if it compiles."""
    try:
        return [w.code for w in check(text).warnings]
    except PCGError as err:
        return err.codes


@pytest.fixture(params=EXAMPLES, ids=[p.stem for p in EXAMPLES])
def example(request: pytest.FixtureRequest) -> pathlib.Path:
    path: pathlib.Path = request.param
    return path


def _env_python(script: str) -> str:
    """The python of a cached tool environment (tools/*.sh sets it up); never skipped under CI."""
    import os
    import subprocess

    env = subprocess.run([str(ROOT / "tools" / script)], capture_output=True, text=True)
    if env.returncode != 0:
        if os.environ.get("CI") == "true":
            pytest.fail(f"tools/{script} failed:\n{env.stderr[-2000:]}")
        pytest.skip(f"tools/{script} could not set up its environment here")
    return env.stdout.strip().splitlines()[-1]


@pytest.fixture(scope="session")
def blender_python() -> str:
    return _env_python("blender_env.sh")


@pytest.fixture(scope="session")
def infinigen_python() -> str:
    return _env_python("infinigen_env.sh")


def run_blender(python: str, args: list[str], timeout: int = 900) -> None:
    import subprocess

    run = subprocess.run(
        [python, str(ROOT / "proc3d" / "blender_runner.py"), *args], capture_output=True, text=True, timeout=timeout
    )
    assert run.returncode == 0, run.stderr[-4000:]


def load_results(outdir: pathlib.Path, counts: list[int]) -> dict[tuple[int, int], object]:
    import numpy as np

    out: dict[tuple[int, int], object] = {}
    for i, n in enumerate(counts):
        for j in range(n):
            base = outdir / f"{i}_{j}"
            if base.with_suffix(".err").exists():
                out[(i, j)] = base.with_suffix(".err").read_text()
            else:
                z = np.load(base.with_suffix(".npz"))
                out[(i, j)] = {k: z[k] for k in z.files}
    return out


def settings_for(program: Program) -> list[dict[str, Value]]:
    """Defaults, then every number at its maximum with bools flipped, then every number at its minimum."""
    high: dict[str, Value] = {}
    low: dict[str, Value] = {}
    for p in program.params:
        if p.type.name == "bool":
            high[p.name] = not p.default
        elif p.min is not None and p.max is not None:
            high[p.name], low[p.name] = p.max, p.min
    return [{}, high, low]


@pytest.fixture(scope="session")
def llama_python() -> str:
    return _env_python("llama_env.sh")


@pytest.fixture(scope="session")
def finetune_python() -> str:
    return _env_python("finetune_env.sh")


@pytest.fixture(scope="session")
def validate(tmp_path_factory: pytest.TempPathFactory):
    """The Khronos glTF validator (npm gltf-validator): a function from files to its reports."""
    import json
    import os
    import subprocess

    env = subprocess.run([str(ROOT / "tools" / "gltf_validator_env.sh")], capture_output=True, text=True)
    if env.returncode != 0:
        if os.environ.get("CI") == "true":
            pytest.fail(f"the glTF validator could not be installed:\n{env.stderr[-2000:]}")
        pytest.skip("the glTF validator (tools/gltf_validator_env.sh) is not available")
    modules = pathlib.Path(env.stdout.strip()) / "node_modules"

    def run(paths: list[pathlib.Path]) -> list[dict]:
        out = subprocess.run(
            ["node", str(ROOT / "tools" / "validate_gltf.cjs"), *map(str, paths)],
            capture_output=True,
            text=True,
            env={**os.environ, "NODE_PATH": str(modules)},
            timeout=300,
            check=True,
        )
        return json.loads(out.stdout)

    return run
