"""`pcgc render`: Blender's Workbench draws the program; a multi-view sheet tiles the views."""

from __future__ import annotations

import os
import struct
import subprocess
import sys

import pytest
from conftest import ROOT

TABLE = ROOT / "examples" / "table.pcg"


def png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    return width, height


@pytest.fixture(scope="module")
def blender_ready():
    env = subprocess.run([str(ROOT / "tools" / "blender_env.sh")], capture_output=True, text=True)
    if env.returncode != 0:
        if os.environ.get("CI") == "true":
            pytest.fail(env.stderr[-2000:])
        pytest.skip("the Blender environment is not available")


def render(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "proc3d.cli", "render", *args], capture_output=True, text=True, timeout=600
    )


def test_single_and_tiled_views(tmp_path, blender_ready):
    one, sheet = tmp_path / "one.png", tmp_path / "sheet.png"
    r = render(str(TABLE), "-o", str(one), "--size", "96x64")
    assert r.returncode == 0, r.stderr
    assert png_size(one) == (96, 64)
    r = render(str(TABLE), "-o", str(sheet), "--size", "96x64", "--views", "3")
    assert r.returncode == 0, r.stderr
    assert png_size(sheet) == (192, 128)  # 3 views tile into 2 × 2


def test_parameters_change_the_picture(tmp_path, blender_ready):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert render(str(TABLE), "-o", str(a), "--size", "96x64").returncode == 0
    assert render(str(TABLE), "-o", str(b), "--size", "96x64", "--set", "legs_on=false").returncode == 0
    assert a.read_bytes() != b.read_bytes()


def test_bad_input_is_a_diagnostic_and_writes_nothing(tmp_path):
    out = tmp_path / "x.png"
    r = render(str(TABLE), "-o", str(out), "--set", "leg_height=99")
    assert r.returncode == 1 and "PCG052" in r.stderr and not out.exists()
    r = subprocess.run(
        [sys.executable, "-m", "proc3d.cli", "render", str(TABLE), "-o", str(out)],
        capture_output=True,
        text=True,
        env={**os.environ, "PROC3D_BLENDER_PYTHON": sys.executable},
        timeout=120,
    )
    assert r.returncode == 1 and "PCG310" in r.stderr and not out.exists()
    assert os.listdir(tmp_path) == []  # no temporary file left behind
