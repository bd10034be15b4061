"""The reference evaluator against real Blender (the bpy wheel), node by node and example by example.

One Blender process builds every graph (proc3d/blender_runner.py), evaluates it through a Geometry
Nodes modifier at each parameter setting, and saves the meshes; each test compares one of them
with the evaluator. Tolerances: positions within 1e-5 (Blender computes in float32), face counts
equal. Where the evaluator does not reproduce Blender's numbering (see ORDER_FREE), vertices are
compared as sorted sets and faces by their sizes.
"""

from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pytest
from conftest import EXAMPLES, ROOT

from proc3d.backends.blender_graph import blender_graph
from proc3d.diagnostics import Diagnostics, Source
from proc3d.driver import check_source
from proc3d.geometry.evaluate import evaluate
from proc3d.ir.core import Program, Value
from proc3d.ir.passes import specialize

ATOL = 1e-5
VOLUME_RTOL = 1e-4
# Nodes whose output the evaluator numbers differently from Blender (Blender's order comes from its
# internal edge order, its subdivision and its triangulator): their programs are compared as vertex
# sets (every vertex within ATOL of one of the other's, both ways) and face-size multisets.
ORDER_FREE = {"extrude", "fill", "ico_sphere"}
# Booleans: manifold3d and Blender's exact solver cut the same solid into different faces, so these
# programs are compared by bounds (within ATOL) and enclosed volume (within VOLUME_RTOL).
BY_VOLUME = {"boolean"}

NODE_CASES = [
    "cube()",
    "cube(size=(1, 2, 3), vertices_x=3, vertices_y=4, vertices_z=2)",
    "cube(size=2, vertices_x=3, vertices_y=3, vertices_z=3)",
    "cylinder()",
    "cylinder(radius=0.3, depth=1.5, vertices=7, side_segments=3, fill_segments=2)",
    'cylinder(vertices=5, fill="triangles", fill_segments=3)',
    'cylinder(vertices=6, fill="none", side_segments=2)',
    "cone()",
    "cone(radius_bottom=1, radius_top=0.4, depth=3, vertices=6, side_segments=2, fill_segments=2)",
    'cone(vertices=5, fill="triangles")',
    "cone(radius_bottom=0, radius_top=1, vertices=4)",
    "uv_sphere()",
    "uv_sphere(radius=2, segments=5, rings=3)",
    "grid()",
    "grid(size_x=2, size_y=3, vertices_x=4, vertices_y=5)",
    "circle(vertices=7)",
    'circle(vertices=6, fill="ngon")',
    'circle(vertices=5, radius=2, fill="triangles")',
    "line(count=5, start=(1, 2, 3), offset=(0.5, 0, 1))",
    "curve_to_mesh(rectangle(width=3, height=1))",
    "curve_to_mesh(curve_circle(radius=2, resolution=9))",
    "curve_to_mesh(curve_line(start=(1, 2, 3), end=(-1, 0, 2)))",
    "cube() |> T(1, 2, 3) |> R(30, 45, 60) |> S(1, 2, 3)",
    "transform(uv_sphere(segments=6, rings=4), translation=(1, 0, 0), rotation=(10, 20, 30), scale=(2, 1, 0.5))",
    "join(cube(), uv_sphere(segments=4, rings=3), grid())",
    "switch(true, cube(), uv_sphere())",
    "switch(false, cube(), uv_sphere())",
    "instance(grid(vertices_x=3, vertices_y=2), cone(vertices=4), rotation=(0, 90, 45), scale=(1, 2, 0.5))",
    "join(instance(line(count=3), cube(size=0.2)), cube())",
    "instance(rectangle(), cylinder(vertices=5, radius=0.1))",
    "flip_faces(uv_sphere(segments=5, rings=4))",
    "curve_to_mesh(fillet(rectangle(width=2, height=1), radius=0.2, count=4))",
    "curve_to_mesh(fillet(rectangle(width=2, height=1), radius=0.9, count=3, limit_radius=true))",
    "curve_to_mesh(curve_circle(radius=2, resolution=12), curve_circle(radius=0.3, resolution=6))",
    "curve_to_mesh(curve_line(start=(0, 0, 0), end=(1, 0, 0)), curve_circle(radius=0.3, resolution=5), fill_caps=true)",
    "curve_to_mesh(curve_line(start=(0, 0, 0), end=(0, 0, 2)), rectangle(width=0.2, height=0.1))",
    "fill(rectangle(width=2, height=1))",
    "fill(fillet(rectangle(width=2, height=1), radius=0.3, count=5))",
    "fill(rectangle()) |> extrude(0.5)",
    "grid(vertices_x=3, vertices_y=3) |> extrude(-0.2)",
    "torus()",
    "torus(2, 0.5, 12, 6)",
    'mirror(cube() |> T(1, 0, 0), axis="x")',
    'mirror(cone(vertices=5) |> T(0, 0, 1), axis="z")',
    "array(cube(size=0.5), 4, (1, 0.5, 0))",
    "ico_sphere()",
    "ico_sphere(radius=2, subdivisions=3)",
    'fill(fillet(rectangle(width=2, height=1), radius=0.3, count=3), mode="triangles")',
    "difference(cube(), uv_sphere(radius=0.6))",
    "union(cube(), cube() |> T(0.5, 0.5, 0.5))",
    "intersect(cylinder(vertices=16), cube(size=1.5))",
]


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


def _cases() -> list[tuple[str, Program, list[dict[str, Value]]]]:
    cases = []
    for i, expr in enumerate(NODE_CASES):
        cases.append((f"node{i}: {expr}", check_source(Source(f"out {expr}\n", f"node{i}.pcg")), [{}]))
    for path in EXAMPLES:
        prog = check_source(Source(path.read_text(), str(path)))
        cases.append((path.stem, prog, settings_for(prog)))
    return cases


CASES = _cases()


@pytest.fixture(scope="session")
def blender_meshes(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[int, int], object]:
    env = subprocess.run([str(ROOT / "tools" / "blender_env.sh")], capture_output=True, text=True)
    if env.returncode != 0:
        if os.environ.get("CI") == "true":
            pytest.fail(f"the Blender environment could not be set up:\n{env.stderr[-2000:]}")
        pytest.skip("the Blender environment (tools/blender_env.sh) is not available")
    python = env.stdout.strip().splitlines()[-1]
    tmp = tmp_path_factory.mktemp("blender")
    jobs = [{"graph": blender_graph(prog), "settings": settings} for _, prog, settings in CASES]
    (tmp / "jobs.json").write_text(json.dumps(jobs))
    run = subprocess.run(
        [python, str(ROOT / "proc3d" / "blender_runner.py"), str(tmp / "jobs.json"), str(tmp / "out")],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert run.returncode == 0, run.stderr[-4000:]
    out: dict[tuple[int, int], object] = {}
    for i, (_, _, settings) in enumerate(CASES):
        for j in range(len(settings)):
            base = tmp / "out" / f"{i}_{j}"
            if (base.with_suffix(".err")).exists():
                out[(i, j)] = (base.with_suffix(".err")).read_text()
            else:
                z = np.load(base.with_suffix(".npz"))
                out[(i, j)] = {k: z[k] for k in z.files}
    return out


def _uses(prog: Program, names: set[str]) -> bool:
    from proc3d.geometry.evaluate import prepare

    return any(op.name in names for op in prepare(prog).body)


def _nearest(a: np.ndarray, b: np.ndarray) -> float:
    """The largest distance from a point of `a` to its nearest point of `b`."""
    worst = 0.0
    for start in range(0, len(a), 512):
        d = np.linalg.norm(a[start : start + 512, None, :] - b[None, :, :], axis=2)
        worst = max(worst, float(d.min(axis=1).max()))
    return worst


def _volume(vertices: np.ndarray, sizes: np.ndarray, corners: np.ndarray) -> float:
    # Fan triangles give the exact signed volume even for non-convex planar polygons.
    total, start = 0.0, 0
    for n in sizes:
        f = vertices[corners[start : start + n]]
        start += n
        for k in range(1, n - 1):
            total += float(np.dot(f[0], np.cross(f[k], f[k + 1])))
    return total / 6


@pytest.mark.parametrize("index", range(len(CASES)), ids=[c[0] for c in CASES])
def test_matches_blender(index: int, blender_meshes: dict[tuple[int, int], object]):
    name, prog, settings = CASES[index]
    for j, setting in enumerate(settings):
        theirs = blender_meshes[(index, j)]
        assert not isinstance(theirs, str), f"Blender failed on {name}:\n{theirs}"
        assert isinstance(theirs, dict)
        d = Diagnostics()
        values = specialize.check_values(prog, setting, d)
        assert not d.items
        ours = evaluate(prog, values)
        where = f"{name} at {setting or 'defaults'}"
        if _uses(prog, BY_VOLUME):
            tv = theirs["vertices"]
            np.testing.assert_allclose(ours.vertices.min(0), tv.min(0), atol=ATOL, err_msg=where)
            np.testing.assert_allclose(ours.vertices.max(0), tv.max(0), atol=ATOL, err_msg=where)
            mine = _volume(ours.vertices, ours.face_sizes, ours.corners)
            blender = _volume(tv, theirs["face_sizes"], theirs["corners"])
            assert mine == pytest.approx(blender, rel=VOLUME_RTOL), where
            continue
        assert len(ours.vertices) == len(theirs["vertices"]), where
        assert len(ours.face_sizes) == len(theirs["face_sizes"]), where
        if _uses(prog, ORDER_FREE):
            assert _nearest(ours.vertices, theirs["vertices"]) < ATOL, where
            assert _nearest(theirs["vertices"], ours.vertices) < ATOL, where
            assert sorted(ours.face_sizes.tolist()) == sorted(theirs["face_sizes"].tolist()), where
        else:
            np.testing.assert_allclose(ours.vertices, theirs["vertices"], atol=ATOL, err_msg=where)
            assert ours.face_sizes.tolist() == theirs["face_sizes"].tolist(), where
            assert ours.corners.tolist() == theirs["corners"].tolist(), where
