"""`pcgc extract`: the paper's construction from part hierarchies, checked against the boxes."""

from __future__ import annotations

import json
import os
import pathlib
import time

import numpy as np
import pytest
from extract_data import CATEGORIES, DATA, deep, hierarchy, symmetric_legs, write

from proc3d.cli import main
from proc3d.diagnostics import Source
from proc3d.driver import check_source, compile_program
from proc3d.extract import build, load
from proc3d.extract.batch import find_inputs
from proc3d.geometry.evaluate import evaluate

EXAMPLE = DATA / "example_boxshape.json"
TOL = 1e-5  # exact style; compact style is tested in test_extract_compact.py


def exact(h, name, **kw):
    return build(h, name, style="exact", **kw)


def assert_reproduces(h, text: str) -> None:
    """At the defaults the mesh is the leaf boxes: 8 vertices each, on their corners within 1e-5."""
    mesh = evaluate(check_source(Source(text, "x.pcg")))
    corners = np.concatenate([leaf.box.corners() for leaf in h.root.leaves()])
    assert len(mesh.vertices) == len(corners)
    d = np.linalg.norm(corners[:, None] - mesh.vertices[None], axis=2)
    assert d.min(axis=1).max() < TOL
    assert d.min(axis=0).max() < TOL


def test_the_real_structurenet_chair():
    h = load(EXAMPLE)
    e = exact(h, "chair")
    assert e.leaves == 6
    assert_reproduces(h, e.text)
    program = check_source(Source(e.text, "chair.pcg"))
    names = {p.name for p in program.params}
    # The four legs merged into one part; switches and T/R/S per part, and a global rotation; the
    # single-child chains (chair_back / back_surface / back_single_surface) are one part each.
    assert {
        "leg_on",
        "leg_x",
        "leg_y",
        "leg_z",
        "leg_angle",
        "leg_scale",
        "back_single_surface_on",
        "rotation",
    } <= names
    assert len(names) == 3 * 6 + 1 and "chair_back_on" not in names and "back_surface_on" not in names
    assert e.text.count("leg = join(") == 1
    # Canonical boxes: a sized cube and one turn each, no cancelling pair of moves.
    assert "S(1" not in e.text and "cube(size=1)" not in e.text and "T(0, 0, 0)" not in e.text


def test_turning_a_part_off_removes_its_sub_parts():
    h = load(EXAMPLE)
    program = check_source(Source(exact(h, "chair").text, "chair.pcg"))
    full = evaluate(program)
    no_base = evaluate(program, {"leg_on": False})
    assert len(full.vertices) - len(no_base.vertices) == 4 * 8  # the four legs


def test_moving_a_parent_carries_its_children(tmp_path):
    from proc3d.extract.furniture import generate

    h = load(write(tmp_path / "chair.json", generate("Chair", 1)))  # a back of a frame and a surface
    program = check_source(Source(exact(h, "chair").text, "chair.pcg"))
    assert {"chair_back_z", "back_frame_z", "back_single_surface_z"} <= {p.name for p in program.params}
    base = evaluate(program)
    moved = evaluate(program, {"chair_back_z": 0.1})
    delta = moved.vertices - base.vertices
    back_rows = np.abs(delta[:, 2] - 0.1) < 1e-6
    assert back_rows.sum() == 8 * 4 and np.allclose(delta[~back_rows], 0, atol=1e-7)


def test_y_up_becomes_z_up():
    raw = json.loads(EXAMPLE.read_text())
    h = load(EXAMPLE)
    back = next(leaf for leaf in h.root.leaves() if leaf.label == "back_single_surface")
    y_up_center = raw["children"][0]["children"][0]["children"][0]["box"][:3]
    assert np.allclose(back.box.center, [y_up_center[0], -y_up_center[2], y_up_center[1]])


@pytest.mark.parametrize("category", CATEGORIES)
@pytest.mark.parametrize("seed", range(4))
def test_generated_hierarchies(tmp_path, category, seed):
    path = write(tmp_path / f"{category}{seed}.json", hierarchy(category, seed))
    h = load(path)
    e = exact(h, f"{category.lower()}_{seed}")
    assert_reproduces(h, e.text)


def test_deep_trees_and_every_target(tmp_path):
    path = write(tmp_path / "deep.json", deep(25, 1))
    h = load(path)
    e = exact(h, "deep")
    assert h.root.depth() == 26
    assert_reproduces(h, e.text)
    for target in ("blender", "infinigen", "usd", "openscad", "gltf", "stl", "ir"):
        compile_program(Source(e.text, "deep.pcg"), target)


def test_symmetry_writes_one_leg_and_mirrors(tmp_path):
    h = load(write(tmp_path / "sym.json", symmetric_legs()))
    e = exact(h, "sym")
    plain = exact(h, "sym", symmetry=False)
    assert e.compacted == 3 and e.text.count("mirror(") == 2
    assert len(e.text) < len(plain.text) and e.plain_chars == len(plain.text)
    assert_reproduces(h, e.text)
    assert_reproduces(h, plain.text)


def test_names_are_unique_and_stable(tmp_path):
    data = {
        "label": "table",
        "box": [0] * 12,
        "children": [
            {"label": "top", "children": [{"label": "bar", "box": [0, 0, 0, 1, 1, 1, 1, 0, 0, 0, 1, 0]}]},
            {"label": "base", "children": [{"label": "bar", "box": [0, 1, 0, 1, 1, 1, 1, 0, 0, 0, 1, 0]}]},
            {"label": "in", "box": [0, 2, 0, 1, 1, 1, 1, 0, 0, 0, 1, 0]},
        ],
    }
    a = exact(load(write(tmp_path / "t.json", data)), "t").text
    b = exact(load(write(tmp_path / "t2.json", data)), "t").text
    assert a.splitlines()[1:] == b.splitlines()[1:]  # the same but for the source line
    program = check_source(Source(a, "t.pcg"))
    names = {p.name for p in program.params}
    assert {"top_bar_on", "base_bar_on", "in_part_on"} <= names


def test_partnet_folder_with_a_flat_part(tmp_path):
    shape = tmp_path / "shape1"
    (shape / "objs").mkdir(parents=True)
    rng = np.random.default_rng(0)
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    (shape / "objs" / "leg1.obj").write_text("".join(f"v {x} {y} {z}\n" for x, y, z in cube * [0.1, 0.5, 0.1]))
    (shape / "objs" / "seat.obj").write_text("".join(f"v {x} {y} {z}\n" for x, y, z in rng.uniform(0, 1, (50, 3))))
    (shape / "objs" / "panel.obj").write_text(
        "".join(f"v {x} 0.5 {z}\nf 1 2 3\n" for x, z in rng.uniform(0, 1, (10, 2)))
    )
    tree = [
        {
            "name": "chair",
            "id": 0,
            "children": [
                {"name": "leg", "id": 1, "objs": ["leg1"]},
                {"name": "seat", "id": 2, "objs": ["seat"]},
                {"name": "panel", "id": 3, "objs": ["panel"]},
            ],
        }
    ]
    (shape / "result_after_merging.json").write_text(json.dumps(tree))
    h = load(shape)
    assert any("flat" in n for n in h.notes)
    leg = next(leaf for leaf in h.root.leaves() if leaf.label == "leg")
    assert np.allclose(sorted(np.linalg.norm(leg.box.axes, axis=0)), [0.1, 0.1, 0.5])  # PCA extents
    assert_reproduces(h, exact(h, "shape1").text)


def test_mesh_file_with_named_parts(tmp_path):
    import trimesh

    scene = trimesh.Scene()
    scene.add_geometry(trimesh.creation.box((0.1, 0.1, 0.5)), node_name="leg.001", geom_name="leg.001")
    scene.add_geometry(trimesh.creation.box((0.6, 0.6, 0.05)), node_name="seat", geom_name="seat")
    path = tmp_path / "stool.glb"
    scene.export(str(path))
    h = load(path)
    assert sorted(c.label for c in h.root.children) == ["leg", "seat"]
    assert_reproduces(h, exact(h, "stool").text)


def test_batch_survives_bad_files_resumes_and_reports(tmp_path, capsys):
    src, out = tmp_path / "in", tmp_path / "out"
    for i in range(20):
        write(src / f"chair{i:02d}.json", hierarchy("Chair", i))
    (src / "broken.json").write_text('{"label": "chair", "children": [')
    write(src / "nobox.json", {"label": "chair", "children": [{"label": "leg"}]})
    pn = src / "partnet_missing"
    pn.mkdir()
    (pn / "result_after_merging.json").write_text(
        json.dumps([{"name": "chair", "children": [{"name": "leg", "objs": ["gone"]}]}])
    )
    code = main(["extract", str(src), "--out", str(out), "-j", "2"])
    err = capsys.readouterr().err
    assert code == 1
    assert "20 written, 0 skipped (up to date), 3 failed" in err
    assert "broken.json: malformed JSON" in err and "nobox.json" in err and "cannot read gone.obj" in err
    assert sorted(p.name for p in out.iterdir()) == [f"chair{i:02d}.pcg" for i in range(20)]
    # Resumed: nothing is rewritten; a touched input is.
    time.sleep(0.01)
    os.utime(src / "chair03.json")
    main(["extract", str(src), "--out", str(out), "-j", "1"])
    err = capsys.readouterr().err
    assert "1 written, 19 skipped (up to date), 3 failed" in err
    assert len(list(find_inputs(src))) == 23


def test_single_input_errors_are_diagnostics(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    out = tmp_path / "bad.pcg"
    assert main(["extract", str(bad), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "error[PCG500]" in err and "malformed JSON" in err and not out.exists()


def test_extracted_programs_compile_to_every_target():
    text = exact(load(EXAMPLE), "chair").text
    for target in ("blender", "infinigen", "usd", "openscad", "gltf", "glb", "stl", "obj", "ply", "ir"):
        compile_program(Source(text, "chair.pcg"), target)


def test_hostile_labels_stay_names_and_strings(tmp_path):
    data = {
        "label": 'chair"\n) out cube(',
        "children": [
            {"label": 'leg" @x\nout', "box": [0, 0, 0, 1, 1, 1, 1, 0, 0, 0, 1, 0]},
            {"label": "1 bad-name\\", "box": [2, 0, 0, 1, 1, 1, 1, 0, 0, 0, 1, 0]},
        ],
    }
    h = load(write(tmp_path / "h.json", data))
    e = exact(h, "h")
    program = check_source(Source(e.text, "h.pcg"))
    assert all(p.name.isidentifier() for p in program.params)
    assert_reproduces(h, e.text)


def test_dataset_pairs(tmp_path, capsys):
    out = tmp_path / "progs"
    main(["extract", str(EXAMPLE), "-o", str(out / "chair.pcg")])
    (out / "broken.pcg").write_text("out cube(\n")
    captions = tmp_path / "captions.jsonl"
    captions.write_text(json.dumps({"id": "chair", "captions": ["a chair with four legs", "a dining chair"]}) + "\n")
    pairs = tmp_path / "pairs.jsonl"
    code = main(
        [
            "dataset",
            str(out),
            str(pathlib.Path(__file__).parent.parent / "examples" / "table.pcg"),
            "--captions",
            str(captions),
            "-o",
            str(pairs),
        ]
    )
    err = capsys.readouterr().err
    assert code == 1 and "skipped" in err and "broken.pcg" in err  # reported, the rest written
    rows = [json.loads(line) for line in pairs.read_text().splitlines()]
    assert [r["id"] for r in rows] == ["chair#0", "chair#1", "table"]
    assert rows[0]["instruction"] == "a chair with four legs" and rows[0]["instruction_source"] == "caption"
    assert rows[2]["instruction"] == "A table with top and legs." and rows[2]["instruction_source"] == "labels"
    assert rows[0]["category"] == "chair" and rows[0]["parts"] == ["seat", "legs", "back"]
    assert set(rows[0]) == {
        "id",
        "instruction",
        "instruction_source",
        "program",
        "category",
        "parts",
        "params",
        "tokens",
        "source",
    }
    check_source(Source(rows[0]["program"], "chair.pcg"))  # the program is the file, verbatim


def test_single_extract_reports_symmetry(tmp_path, capsys):
    src = write(tmp_path / "sym.json", symmetric_legs())
    assert main(["extract", str(src), "-o", str(tmp_path / "sym.pcg")]) == 0
    assert "symmetry wrote 3 boxes as copies" in capsys.readouterr().err


def test_a_program_too_large_to_read_back_is_refused(tmp_path, capsys):
    # 695 boxes make a 139 KB program, which pcgc would refuse to read (PCG006): extract says so
    # with PCG500 and writes nothing, and a batch lists it as failed and goes on.
    from proc3d.lang.parser import MAX_SOURCE_BYTES

    big = write(tmp_path / "in" / "big.json", hierarchy("Table", 6, max_depth=8))
    write(tmp_path / "in" / "small.json", hierarchy("Chair", 1))
    assert main(["extract", str(big), "-o", str(tmp_path / "big.pcg")]) == 1
    err = capsys.readouterr().err
    assert "error[PCG500]" in err and f"over the {MAX_SOURCE_BYTES:,} bytes pcgc reads" in err
    assert "keep symmetry on" in err and not (tmp_path / "big.pcg").exists()
    assert main(["extract", str(tmp_path / "in"), "--out", str(tmp_path / "out")]) == 1
    assert sorted(p.name for p in (tmp_path / "out").glob("*.pcg")) == ["small.pcg"]
