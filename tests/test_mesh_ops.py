"""The mesh nodes of issue 16 in the evaluator alone (tests/test_conformance.py compares them with
Blender): what Blender measured does, kept here where no Blender is needed."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import proc3d
from proc3d.diagnostics import PCGError


def mesh(text: str, tmp_path) -> proc3d.Model:
    path = tmp_path / "m.pcg"
    path.write_text(text)
    return proc3d.load(str(path))


def test_merge_keeps_the_first_vertex_at_the_mean_position(tmp_path):
    m = mesh(
        "sq = grid(vertices_x=2, vertices_y=2)\nout merge_by_distance(join(sq, sq |> T(0.0005, 0, 0)))\n",
        tmp_path,
    ).mesh()
    assert len(m.vertices) == 4 and len(m.face_sizes) == 1  # the second face is the first one again
    assert m.vertices[:, 0].min() == pytest.approx(-0.49975)


def test_merge_at_distance_zero_merges_nothing(tmp_path):
    m = mesh("out merge_by_distance(join(cube(), cube()), distance=0)\n", tmp_path).mesh()
    assert len(m.vertices) == 16


def test_subdivide_counts(tmp_path):
    model = mesh("in n = 1 [0, 6]\nout subdivide_mesh(cube(), n)\n", tmp_path)
    for n, faces in [(0, 6), (1, 24), (2, 96), (3, 384)]:
        model.set(n=n)
        m = model.mesh()
        assert len(m.face_sizes) == faces
        assert len(m.vertices) == faces + 2  # a closed quad mesh of genus 0: V = F + 2


def test_mesh_to_curve_chains_loops_and_open_chains(tmp_path):
    model = mesh("out mesh_to_curve(join(line(count=3), circle(vertices=4) |> T(5, 0, 0)))\n", tmp_path)
    splines = model.curves().splines
    assert [(len(s.points), s.cyclic) for s in splines] == [(3, False), (4, True)]


def test_hull_without_manifold3d_is_pcg331_at_the_node(monkeypatch):
    monkeypatch.setitem(sys.modules, "manifold3d", None)
    with pytest.raises(PCGError) as err:
        proc3d.compile("out convex_hull(cube())\n", "stl", filename="h.pcg")
    assert err.value.codes == ["PCG331"]
    assert "proc3d[mesh]" in str(err.value)


def test_hull_of_a_cube_is_six_quads(tmp_path):
    m = mesh("out convex_hull(join(cube(), cube(size=0.5)))\n", tmp_path).mesh()
    assert sorted(m.face_sizes.tolist()) == [4] * 6
    assert np.abs(m.vertices).max() == 0.5
