"""Targets obj, stl and ply: baked meshes that reload with the evaluator's geometry."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT

from proc3d.diagnostics import Diagnostics, Source
from proc3d.driver import check_source
from proc3d.geometry.evaluate import evaluate
from proc3d.ir.passes import specialize

trimesh = pytest.importorskip("trimesh")
TABLE = ROOT / "examples" / "table.pcg"


@pytest.mark.parametrize("target", ["obj", "stl", "ply"])
def test_mesh_targets_reload_with_the_same_geometry(tmp_path, target):
    out = tmp_path / f"table.{target}"
    cmd = [
        sys.executable,
        "-m",
        "proc3d.cli",
        str(TABLE),
        "--target",
        target,
        "-o",
        str(out),
        "--set",
        "leg_height=1.0",
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    prog = check_source(Source(TABLE.read_text(), str(TABLE)))
    values = specialize.check_values(prog, {"leg_height": 1.0}, Diagnostics())
    ours = evaluate(prog, values)
    loaded = trimesh.load(str(out), file_type=target, process=False)
    np.testing.assert_allclose(loaded.bounds, [ours.vertices.min(0), ours.vertices.max(0)], atol=1e-5)
    triangles = int(np.sum(np.maximum(ours.face_sizes - 2, 0)))
    assert len(loaded.faces) == triangles
    again = tmp_path / f"again.{target}"
    subprocess.run([*cmd[:-4], "-o", str(again), *cmd[-2:]], check=True, capture_output=True, timeout=120)
    assert again.read_bytes() == out.read_bytes()  # deterministic


def test_refused_mesh_writes_nothing(tmp_path):
    src = tmp_path / "huge.pcg"
    src.write_text("out grid(vertices_x=10000, vertices_y=5000)\n")
    out = tmp_path / "huge.stl"
    cmd = [sys.executable, "-m", "proc3d.cli", str(src), "--target", "stl", "-o", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and "PCG400" in r.stderr and not out.exists()
