"""Targets gltf and glb: valid per the Khronos validator (0 errors, 0 warnings), Y-up, a node per part."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest
from conftest import EXAMPLES, ROOT

from proc3d.diagnostics import Diagnostics, Source
from proc3d.driver import check_source, compile_program
from proc3d.geometry.evaluate import evaluate
from proc3d.ir.passes import specialize

pygltflib = pytest.importorskip("pygltflib")


def _settings(path: pathlib.Path) -> list[dict[str, object]]:
    prog = check_source(Source(path.read_text(), str(path)))
    flipped = {p.name: not p.default for p in prog.params if p.type.name == "bool"}
    high = {p.name: p.max for p in prog.params if p.max is not None}
    return [{}, flipped, high]


def test_every_example_validates(tmp_path, validate):
    files = []
    for path in EXAMPLES:
        for i, setting in enumerate(_settings(path)):
            for target in ("gltf", "glb"):
                _, data = compile_program(Source(path.read_text(), str(path)), target, setting)
                out = tmp_path / f"{path.stem}-{i}.{target}"
                out.write_bytes(data.encode() if isinstance(data, str) else data)
                files.append(out)
    reports = validate(files)
    bad = [r for r in reports if r["errors"] or r["warnings"]]
    assert not bad, bad
    assert len(reports) == len(files)


def test_y_up_parts_and_extras():
    path = ROOT / "examples" / "table.pcg"
    prog = check_source(Source(path.read_text(), str(path)))
    _, text = compile_program(Source(path.read_text(), str(path)), "gltf", {"leg_height": 1.0})
    doc = json.loads(text)
    root = doc["nodes"][0]
    assert root["name"] == "table"
    assert [doc["nodes"][i]["name"] for i in root["children"]] == ["top", "legs"]
    params = {p["name"]: p for p in root["extras"]["pcg"]["params"]}
    assert (
        params["leg_height"]["value"] == 1.0
        and params["leg_height"]["min"] == 0.2
        and params["leg_height"]["max"] == 1.5
    )
    # Y-up: the table's height (PCG z) is glTF y; PCG y is glTF -z.
    ours = evaluate(prog, specialize.check_values(prog, {"leg_height": 1.0}, Diagnostics()))
    top_y = max(doc["accessors"][i]["max"][1] for i in range(0, len(doc["accessors"]), 2))
    assert top_y == pytest.approx(ours.vertices[:, 2].max(), abs=1e-6)
    z_min = min(doc["accessors"][i]["min"][2] for i in range(0, len(doc["accessors"]), 2))
    assert z_min == pytest.approx(-ours.vertices[:, 1].max(), abs=1e-6)


def test_glb_reloads_with_trimesh_and_is_deterministic(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    path = ROOT / "examples" / "bed.pcg"
    a, b = tmp_path / "a.glb", tmp_path / "b.glb"
    for out in (a, b):
        subprocess.run(
            [sys.executable, "-m", "proc3d.cli", str(path), "--target", "gltf", "-o", str(out)], check=True, timeout=120
        )
    assert a.read_bytes() == b.read_bytes()
    scene = trimesh.load(str(a))
    prog = check_source(Source(path.read_text(), str(path)))
    ours = evaluate(prog)
    total = sum(len(g.vertices) for g in scene.geometry.values())
    starts = np.concatenate([[0], np.cumsum(ours.face_sizes)])
    per_part: dict[int, set[int]] = {}
    for f, part in enumerate(ours.face_part):
        per_part.setdefault(int(part), set()).update(ours.corners[starts[f] : starts[f + 1]].tolist())
    assert total == sum(len(v) for v in per_part.values())  # each part carries exactly its own vertices
    bounds = scene.bounds
    np.testing.assert_allclose(bounds[1][1], ours.vertices[:, 2].max(), atol=1e-5)  # up is y
