"""`pcgc extract --style compact`: named dimensions, attached parts and symmetry, on the real
StructureNet chair and on assembled furniture (proc3d/extract/furniture.py), checked by what the
reference evaluator builds from the program, not by the extractor's own model."""

from __future__ import annotations

import json
import os
import re

import numpy as np
import pytest
from extract_data import DATA, write

from proc3d.cli import main
from proc3d.diagnostics import Source
from proc3d.driver import check_source, compile_program
from proc3d.extract import build, load
from proc3d.extract.check import attachment_failures, built_boxes, contacts, deviation
from proc3d.extract.dataset import token_counter
from proc3d.extract.furniture import CATEGORIES, generate

EXAMPLE = DATA / "example_boxshape.json"
# The bound docs/extract.md states for compact style: every input corner within 5% of the shape's
# diagonal of its box in the program (snaps of 3° and 2% of the diagonal, added up over a box's
# faces, its symmetry and its contacts). Exact style is held to 1e-5 in test_extract.py.
COMPACT_TOL = 0.05


def compact(path):
    h = load(path)
    e = build(h, "shape")
    return h, e, check_source(Source(e.text, "shape.pcg"))


def fidelity(h, program) -> float:
    expected = [leaf.box.corners() for leaf in h.root.leaves()]
    pts = np.concatenate(expected)
    return deviation(expected, built_boxes(program)) / float(np.linalg.norm(pts.max(0) - pts.min(0)))


def test_the_real_chair_is_compact():
    h, e, program = compact(EXAMPLE)
    names = [p.name for p in program.params]
    assert names == [
        "seat_width",
        "seat_depth",
        "seat_height",
        "seat_thickness",
        "leg_thickness",
        "back_height",
        "back_tilt",
        "back_on",
    ]
    assert len(names) <= 12 and e.params == len(names)
    count = token_counter()
    if count is None:
        assert not os.environ.get("CI"), "tiktoken's o200k file must be on disk under CI"
        pytest.skip("tiktoken's o200k file is not on disk")
    assert count(e.text) <= 600  # labels and ranges included (2,816 in the exact style before)
    # The four legs, 1.6-2.2° off axis and centimetres from symmetric, are one leg on a rectangle's corners.
    assert "instance(rectangle(seat_width - leg_thickness, seat_depth - leg_thickness)" in e.text
    assert e.compacted == 3
    assert fidelity(h, program) <= COMPACT_TOL


def test_canonical_parts_have_no_identity_or_cancelling_transforms():
    for path in [EXAMPLE]:
        text = build(load(path), "x").text
        body = "\n".join(line for line in text.splitlines() if not line.startswith(("#", "in ")))
        assert "S(" not in body  # sized cubes, not unit cubes scaled
        assert not re.search(r"[TR]\(0, 0, 0\)", body)
        assert body.count("cube(") == body.count("cube(size=(")
        # one T per placement: no T(...) |> T(...) pairs
        assert not re.search(r"\|> T\([^()]*\) \|> T\(", body)


def test_raising_the_seat_moves_the_parts_on_it_and_lengthens_the_legs():
    _, _, program = compact(EXAMPLE)
    base = built_boxes(program)
    raised = built_boxes(program, {"seat_height": 0.9})
    dz = 0.9 - next(p.default for p in program.params if p.name == "seat_height")
    floor = min(float(b[:, 2].min()) for b in base)
    for before, after in zip(base, raised, strict=True):
        if before[:, 2].min() <= floor + 1e-9:  # a leg: still on the floor, longer by dz
            assert after[:, 2].min() == pytest.approx(floor, abs=1e-9)
            assert np.ptp(after[:, 2]) - np.ptp(before[:, 2]) == pytest.approx(dz, abs=1e-6)
        else:  # the seat and the back: moved up by dz, unchanged in shape
            assert np.allclose(after - before, [0, 0, dz], atol=1e-6)


def test_every_contact_holds_over_every_parameter_range_on_the_real_chair():
    _, _, program = compact(EXAMPLE)
    assert len(contacts(built_boxes(program))) >= 5  # the legs under the seat, the back on it
    assert attachment_failures(program, (0.0, 0.25, 0.75, 1.0)) == []


@pytest.mark.parametrize("category", CATEGORIES)
@pytest.mark.parametrize("seed", range(4))
def test_generated_furniture_keeps_its_contacts(tmp_path, category, seed):
    h, _, program = compact(write(tmp_path / f"{category}{seed}.json", generate(category, seed)))
    assert any(p.name.endswith(("_height", "_width")) for p in program.params)
    assert fidelity(h, program) <= COMPACT_TOL
    assert attachment_failures(program) == []


@pytest.mark.parametrize("category", CATEGORIES)
def test_exact_furniture_has_its_symmetry_found(tmp_path, category):
    h, e, program = compact(write(tmp_path / "f.json", generate(category, 1, noise=0.0)))
    legs = [leaf for leaf in h.root.leaves() if leaf.label in ("leg", "foot")]
    if len(legs) == 4:
        assert "instance(rectangle(" in e.text
    assert fidelity(h, program) <= COMPACT_TOL


def test_parts_too_far_from_symmetric_stay_separate(tmp_path):
    data = generate("Table", 2, noise=0.0)
    legs = _find(data, "leg")
    legs[0]["box"][0] += 0.2  # one leg 20 cm out of its corner: beyond 2% of the diagonal
    h, e, program = compact(write(tmp_path / "t.json", data))
    assert "instance(rectangle(" not in e.text and e.compacted == 0
    assert len(built_boxes(program)) == len(h.root.leaves())


def test_outside_the_five_categories_parts_get_sizes_and_positions(tmp_path):
    data = {
        "label": "lamp",
        "children": [
            {"label": "base", "box": [0, 0.02, 0, 0.3, 0.04, 0.3, 1, 0, 0, 0, 1, 0]},
            {"label": "pole", "box": [0, 0.54, 0, 0.03, 1.0, 0.03, 1, 0, 0, 0, 1, 0]},
        ],
    }
    h, _, program = compact(write(tmp_path / "lamp.json", data))
    names = {p.name for p in program.params}
    assert {"base_size_x", "base_size_y", "base_size_z", "base_x", "pole_size_z", "pole_z"} <= names
    assert fidelity(h, program) <= 1e-6
    wide = built_boxes(program, {"base_size_x": 0.6})
    assert max(np.ptp(b[:, 0]) for b in wide) == pytest.approx(0.6, abs=1e-6)


def test_compact_programs_compile_to_every_target(tmp_path):
    for category in CATEGORIES:
        text = build(load(write(tmp_path / f"{category}.json", generate(category, 3))), "x").text
        for target in ("blender", "infinigen", "usd", "openscad", "gltf", "ir"):
            compile_program(Source(text, "x.pcg"), target)


def test_cli_styles(tmp_path, capsys):
    out = tmp_path / "c.pcg"
    assert main(["extract", str(EXAMPLE), "-o", str(out)]) == 0
    assert "(compact)" in out.read_text()
    assert main(["extract", str(EXAMPLE), "-o", str(out), "--style", "exact"]) == 0
    assert "(exact)" in out.read_text() and "leg_scale" in out.read_text()


BAD = {
    "nan.json": ([float("nan")] + [0.0] * 2 + [1, 1, 1, 1, 0, 0, 0, 1, 0], "not finite"),
    "negative.json": ([0, 0, 0, -1, 1, 1, 1, 0, 0, 0, 1, 0], "negative edge length"),
    "skew.json": ([0, 0, 0, 1, 1, 1, 1, 0, 0, 0.5, 0.866, 0], "not square"),
    "zero_dir.json": ([0, 0, 0, 1, 1, 1, 0, 0, 0, 0, 1, 0], "zero direction"),
}


def test_degenerate_boxes_are_reported_per_file_and_counted(tmp_path, capsys):
    src = tmp_path / "in"
    for i in range(3):
        write(src / f"chair{i}.json", generate("Chair", i))
    for name, (box, _) in BAD.items():
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        (src / name).write_text(json.dumps({"label": "chair", "children": [{"label": "leg", "box": box}]}))
    flat = {"label": "chair", "children": [{"label": "leg", "box": [0, 0, 0, 0, 1, 1, 1, 0, 0, 0, 1, 0]}]}
    write(src / "flat.json", flat)
    (src / "missing.json").write_text(json.dumps({"label": "chair", "children": [None]}))
    code = main(["extract", str(src), "--out", str(tmp_path / "out"), "-j", "1"])
    err = capsys.readouterr().err
    assert code == 1
    assert "4 written, 0 skipped (up to date), 5 failed" in err
    assert "failed: 4 degenerate box, 1 malformed node" in err
    for name, (_, reason) in BAD.items():
        assert re.search(rf"{name}: root/chair/leg: a degenerate box: .*{reason}", err), name
    assert "flat.json: root/chair/leg: flat: thickened to 1 mm" in err


def _find(node, label):
    if node.get("label") == label and "box" in node and not node.get("children"):
        return [node]
    return [x for c in node.get("children", []) for x in _find(c, label)]


def test_unknown_labels_are_noted_per_file(tmp_path, capsys):
    data = generate("Chair", 2)
    data["children"].append({"id": 99, "label": "wing", "box": [0, 0.5, 0.3, 0.1, 0.1, 0.1, 1, 0, 0, 0, 1, 0]})
    src = write(tmp_path / "in" / "winged.json", data)
    write(tmp_path / "in" / "plain.json", generate("Chair", 3))
    text = build(load(src), "w").text
    assert "# note: unknown label 'wing': not PartNet's chair labels" in text
    assert main(["extract", str(tmp_path / "in"), "--out", str(tmp_path / "out"), "-j", "1"]) == 0
    err = capsys.readouterr().err
    assert "2 written" in err and "1 with notes" in err and "winged.json: unknown label 'wing'" in err


def test_the_docs_name_every_category_parameter():
    import pathlib

    from proc3d.extract.categories import CATEGORIES as TABLE

    doc = (pathlib.Path(__file__).parent.parent / "docs" / "extract.md").read_text()
    for c in TABLE:
        names = [c.root, *c.body, c.width, c.depth, c.height, c.thickness, *c.legs]
        names += [x for u in c.uppers for x in (u.label, u.height, u.tilt) if x]
        for name in names:
            assert name in doc, name


def _chair(*extra):
    """A chair of axis-aligned boxes (StructureNet, Y-up): a seat on four legs, and `extra` children."""
    box = [0, 0.45, 0, 0.5, 0.05, 0.5, 1, 0, 0, 0, 1, 0]
    legs = [
        {"label": "leg", "box": [x, 0.2125, z, 0.05, 0.425, 0.05, 1, 0, 0, 0, 1, 0]}
        for x in (-0.2, 0.2)
        for z in (-0.2, 0.2)
    ]
    return {"label": "chair", "children": [{"label": "chair_seat", "box": box}, *legs, *extra]}


CORNER_CASES = {
    # a back leaning 10° forward: its tilt's range takes the default in
    "forward back": _chair(
        {
            "label": "chair_back",
            "children": [
                {"label": "back_surface", "box": [0, 0.746, -0.182, 0.5, 0.55, 0.04, 1, 0, 0, 0, 0.9848, 0.1736]}
            ],
        }
    ),
    # labels that are also the names of a switch and of a switch's unit
    "names": _chair(
        {"label": "back_on", "box": [0, 0.7, -0.23, 0.5, 0.5, 0.04, 1, 0, 0, 0, 1, 0]},
        {"label": "arms", "box": [0.3, 0.6, 0, 0.05, 0.2, 0.4, 1, 0, 0, 0, 1, 0]},
        {"label": "chair_arm", "box": [-0.3, 0.6, 0, 0.05, 0.2, 0.4, 1, 0, 0, 0, 1, 0]},
    ),
    # a chair of legs only: no body, so per-part sizes, and every leg written
    "no body": {"label": "chair", "children": _chair()["children"][1:]},
    # parts `a` and `a_size` outside the categories: `a_size_x` twice
    "generic names": {
        "label": "lamp",
        "children": [
            {"label": "a", "box": [0, 0.5, 0, 0.2, 1, 0.2, 1, 0, 0, 0, 1, 0]},
            {"label": "a_size", "box": [0, 1.1, 0, 0.4, 0.2, 0.4, 1, 0, 0, 0, 1, 0]},
        ],
    },
    # a seat turned 20° about the vertical: not a frame to measure; per-part sizes
    "turned seat": {
        "label": "chair",
        "children": [
            {"label": "chair_seat", "box": [0, 0.45, 0, 0.5, 0.05, 0.5, 0.9397, 0, 0.342, 0, 1, 0]},
            *_chair()["children"][1:],
        ],
    },
}


@pytest.mark.parametrize("case", CORNER_CASES)
def test_corner_cases_check_and_keep_every_box(tmp_path, case):
    h, e, program = compact(write(tmp_path / "c.json", CORNER_CASES[case]))
    assert fidelity(h, program) <= COMPACT_TOL  # every box is there (a missing one is infinitely far)
    assert len({p.name for p in program.params}) == len(program.params)
    if case == "forward back":
        tilt = next(p for p in program.params if p.name == "back_tilt")
        assert tilt.default == pytest.approx(-10, abs=0.5) and tilt.min <= tilt.default
    if case == "names":  # the plain part `arms` gives way to the switch's unit `arms`
        assigned = set(re.findall(r"^(\w+) =", e.text, re.M))
        assert {"arms", "arms_part", "back_on"} <= assigned and "arms_on" in {p.name for p in program.params}
    if case in ("no body", "turned seat"):
        assert "# note" in e.text or "size_x" in e.text


def test_ranges_keep_every_box_a_quarter_of_its_size(tmp_path):
    from proc3d.extract.check import _edges

    def sizes(program, values=None):
        return [np.sort(np.linalg.norm(np.array(_edges(b)), axis=1)) for b in built_boxes(program, values)]

    for category in CATEGORIES:
        for seed in range(3):
            _, _, program = compact(write(tmp_path / f"{category}{seed}.json", generate(category, seed)))
            base = sizes(program)
            for p in program.params:
                if p.type.name != "float":
                    continue
                for value in (p.min, p.max):
                    for before, after in zip(base, sizes(program, {p.name: value}), strict=True):
                        assert np.all(after >= 0.25 * before - 1e-6), (category, seed, p.name, value)


def test_a_shape_far_from_the_origin_keeps_its_digits(tmp_path):
    data = generate("Chair", 1)

    def shift(node):
        if "box" in node:
            node["box"][0] += 1e4
        for c in node.get("children", []):
            shift(c)

    shift(data)
    h, e, program = compact(write(tmp_path / "far.json", data))
    assert "|> T(1000" in e.text
    assert fidelity(h, program) <= COMPACT_TOL


def test_a_single_extraction_is_checked_before_it_is_written(tmp_path, capsys, monkeypatch):
    from proc3d.extract import compact as module

    real = module.write

    def broken(*args, **kwargs):
        out = real(*args, **kwargs)
        out.text += "in seat_width = 1.0\n"  # defined twice: what a naming bug would write
        return out

    monkeypatch.setattr(module, "write", broken)
    out = tmp_path / "c.pcg"
    assert main(["extract", str(EXAMPLE), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "error[PCG500]" in err and "does not check (PCG014" in err and "a bug in pcgc extract" in err
    assert not out.exists()
