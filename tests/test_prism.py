"""`prism` is a closed solid: its STL is watertight (trimesh) for every kind of outline, and it
encloses the outline's area times the height, whichever way the outline runs or the height goes."""

from __future__ import annotations

import pytest

import proc3d
from proc3d.geometry.data import Mesh

OUTLINES = {
    "rectangle": ("rectangle(2, 1)", 2.0),
    "circle": ("curve_circle(radius=1, resolution=24)", None),
    "arc": ("arc(radius=1, sweep_angle=200, resolution=9)", None),
    "pie slice": ("arc(radius=1, sweep_angle=90, resolution=6, connect_center=true)", None),
    "clockwise": ("arc(radius=1, sweep_angle=-200, resolution=9)", None),
    "mirrored rectangle": ("rectangle(2, 1) |> S(-1, 1, 1)", 2.0),
    "rounded": ("fillet(rectangle(2, 1), radius=0.3, count=5)", None),
}


def _mesh(text: str, tmp_path) -> Mesh:
    path = tmp_path / "p.pcg"
    path.write_text(text)
    return proc3d.load(str(path)).mesh()


@pytest.mark.parametrize("height", [0.3, -0.4])
@pytest.mark.parametrize("outline", sorted(OUTLINES))
def test_the_stl_is_watertight(outline: str, height: float, tmp_path):
    trimesh = pytest.importorskip("trimesh")
    curve, area = OUTLINES[outline]
    stl = tmp_path / "p.stl"
    stl.write_bytes(proc3d.compile(f"out prism({curve}, {height})\n", "stl"))  # type: ignore[arg-type]
    # Unprocessed: no vertex merging by trimesh, so the STL's own triangles must close.
    mesh = trimesh.load(str(stl), process=False)
    mesh.merge_vertices(digits_vertex=9)  # an STL repeats each corner per triangle; only exact ones join
    assert mesh.is_watertight, outline
    assert mesh.is_winding_consistent, outline
    assert mesh.volume > 0, "outward faces"
    flat = _mesh(f"out fill({curve})\n", tmp_path).to_trimesh()
    assert mesh.volume == pytest.approx(flat.area * abs(height), rel=1e-6)  # the STL is float32
    if area is not None:
        assert flat.area == pytest.approx(area)


def test_the_extrusion_alone_is_open(tmp_path):
    # The paper's table top: Blender's Extrude Mesh moves the face, so nothing closes the bottom.
    open_top = _mesh("out rectangle(2, 1) |> fill |> extrude(0.1)\n", tmp_path).to_trimesh()
    assert not open_top.is_watertight  # type: ignore[attr-defined]
