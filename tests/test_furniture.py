"""proc3d.extract.furniture: assembled furniture hierarchies, checked after `hierarchy.load` (Z-up:
the floor is z = 0, shapes face -y) against the rules they are built by: legs on the floor under
what they carry, mirror-symmetric legs, a chair back on its seat, touching and never interpenetrating
parts, symmetry and ADJ edges that are true, bounded noise."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from proc3d.extract import build, load
from proc3d.extract.furniture import CATEGORIES, contacts, generate, leaves, separation
from proc3d.extract.hierarchy import Part
from proc3d.extract.labels import label_tree

SEEDS = range(10)
EXACT = 1e-9
# What the legs (or feet, or a surface base) carry, per category: labels of the carried leaves,
# or of the internal node whose leaves they are.
CARRIED = {
    "Chair": {"seat_single_surface"},
    "Table": {"board", "glass"},
    "Bed": {"frame_horizontal_hard_surface"},
    "StorageFurniture": {"cabinet_frame"},
    "TrashCan": {"container"},
}
SUPPORTS = {"leg", "foot", "surface_base", "base_side_panel"}  # on the floor, carrying


def loaded(tmp_path, category: str, seed: int, noise: float = 0.0) -> Part:
    path = tmp_path / f"{category}_{seed}_{noise}.json"
    path.write_text(json.dumps(generate(category, seed, noise=noise)))
    return load(path).root


def walk(part: Part, path: str = ""):
    """(path, part) for every node, pre-order."""
    here = f"{path}/{part.label}" if path else part.label
    yield here, part
    for c in part.children:
        yield from walk(c, here)


def leaf_parts(root: Part, labels: set[str]) -> list[Part]:
    """The leaves labelled one of `labels`, or under a node so labelled."""
    out: list[Part] = []
    for _, p in walk(root):
        if p.label in labels:
            out += p.leaves()
    return out


def corners(parts: list[Part]) -> np.ndarray:
    return np.concatenate([p.box.corners() for p in parts])


def same_points(a: np.ndarray, b: np.ndarray, tol: float = EXACT) -> bool:
    d = np.linalg.norm(a[:, None] - b[None], axis=2)
    return bool(d.min(axis=1).max() < tol and d.min(axis=0).max() < tol)


# ── format and labels ────────────────────────────────────────────────────────────────────────


@pytest.mark.parametrize("category", CATEGORIES)
def test_every_path_is_a_partnet_leaf_and_the_json_loads(tmp_path, category):
    tree = label_tree(category)
    for seed in SEEDS:
        data = generate(category, seed, noise=0.0)
        ids = [i for _, i in _ids(data)]
        assert ids == list(range(len(ids)))  # pre-order, unique
        root = loaded(tmp_path, category, seed)
        assert root.label == min(tree, key=len)
        for path, part in walk(root):
            assert path in tree, path
            if not part.children:
                assert not tree[path], f"{path} is not a leaf in {category}.txt"
                assert part.box is not None
            for e in part.edges:
                assert 0 <= e.a < len(part.children) and 0 <= e.b < len(part.children) and e.a != e.b
                assert e.kind in ("ADJ", "REF_SYM", "TRANS_SYM", "ROT_SYM")


def _ids(node, depth=0):
    yield depth, node["id"]
    for c in node.get("children", []):
        yield from _ids(c, depth + 1)


def test_unknown_category_and_negative_noise_are_refused():
    with pytest.raises(ValueError, match="unknown category"):
        generate("Sofa", 0)
    with pytest.raises(ValueError, match="noise"):
        generate("Chair", 0, noise=-0.1)


def test_the_same_seed_gives_the_same_json_and_seeds_differ():
    for category in CATEGORIES:
        a = json.dumps(generate(category, 5))
        assert a == json.dumps(generate(category, 5))
        assert a == json.dumps(generate(category, 5, noise=0.003))  # the default
        assert len({json.dumps(generate(category, s)) for s in range(6)}) == 6
        assert json.dumps(generate(category, 5, noise=0.0)) != a


def test_optional_parts_vary_with_the_seed():
    def labels(category, seed):
        return {path.rpartition("/")[2].split("#")[0] for path, _ in leaves(generate(category, seed))}

    for category, optional in {
        "Chair": {"arm_sofa_style", "arm_horizontal_bar", "bar_stretcher", "back_frame_vertical_bar"},
        "Table": {"bar", "bar_stretcher"},
        "Bed": {"pillow", "leg", "surface_base", "bed_side_surface_panel"},
        "StorageFurniture": {"shelf", "drawer_front", "cabinet_door_surface", "foot", "base_side_panel", "countertop"},
        "TrashCan": {"cover_lid", "foot", "container_bottom"},
    }.items():
        sets = [labels(category, s) for s in range(40)]
        for label in optional:
            present = sum(label in s for s in sets)
            assert 0 < present < 40, (category, label, present)


# ── assembly ─────────────────────────────────────────────────────────────────────────────────


@pytest.mark.parametrize("category", CATEGORIES)
def test_legs_stand_on_the_floor_under_what_they_carry(tmp_path, category):
    with_legs = 0
    for seed in range(20):
        root = loaded(tmp_path, category, seed)
        all_corners = corners(root.leaves())
        assert abs(all_corners[:, 2].min()) < EXACT  # the shape stands on the floor
        supports = leaf_parts(root, SUPPORTS)
        carried = corners(leaf_parts(root, CARRIED[category]))
        underside = carried[:, 2].min()
        if not supports:
            assert abs(underside) < EXACT  # on the floor itself
            continue
        with_legs += 1
        lo, hi = carried[:, :2].min(axis=0), carried[:, :2].max(axis=0)
        for leg in supports:
            c = leg.box.corners()
            assert abs(c[:, 2].min()) < EXACT
            assert abs(c[:, 2].max() - underside) < EXACT
            assert np.all(c[:, :2] >= lo - EXACT) and np.all(c[:, :2] <= hi + EXACT)  # under it
    assert with_legs >= 3


@pytest.mark.parametrize("category", CATEGORIES)
def test_four_legs_are_mirror_images_across_the_carried_parts_centre_planes(tmp_path, category):
    found = 0
    for seed in range(20):
        root = loaded(tmp_path, category, seed)
        for _, node in walk(root):
            index = [i for i, c in enumerate(node.children) if c.label in ("leg", "foot")]
            legs = [node.children[i] for i in index]
            if not legs:
                continue
            found += 1
            assert len(legs) == 4
            carried = corners(leaf_parts(root, CARRIED[category]))
            center = (carried.min(axis=0) + carried.max(axis=0)) / 2
            points = corners(legs)
            for axis in (0, 1):  # the vertical planes normal to x and to y
                mirrored = points.copy()
                mirrored[:, axis] = 2 * center[axis] - mirrored[:, axis]
                assert same_points(mirrored, points)
            # Every pair of legs has a REF_SYM edge both ways.
            ref = {(e.a, e.b) for e in node.edges if e.kind == "REF_SYM"}
            assert {(a, b) for a in index for b in index if a != b} <= ref
            # The same inset at every corner: the legs are one box moved, all the same size.
            sizes = [np.linalg.norm(leg.box.axes, axis=0) for leg in legs]
            assert all(np.allclose(s, sizes[0], rtol=0, atol=EXACT) for s in sizes)
    assert found >= 3


def test_a_chair_back_rests_on_the_seat_and_leans_backwards(tmp_path):
    tilted = upright = 0
    for seed in range(16):
        root = loaded(tmp_path, "Chair", seed)
        seat = corners(leaf_parts(root, {"seat_single_surface"}))
        back = corners(leaf_parts(root, {"chair_back"}))
        top = seat[:, 2].max()
        assert abs(back[:, 2].min() - top) < EXACT
        # The corners on the seat are within its footprint, on its rear (+y) side.
        low = back[back[:, 2] < top + EXACT]
        lo, hi = seat.min(axis=0), seat.max(axis=0)
        assert np.all(low[:, :2] >= lo[:2] - EXACT) and np.all(low[:, :2] <= hi[:2] + EXACT)
        assert low[:, 1].min() > (lo[1] + hi[1]) / 2
        assert back.mean(axis=0)[1] > seat.mean(axis=0)[1]  # the back is at +y: chairs face -y
        # The lean: the back's up axis turned from +z towards +y (backwards), by at most 15°.
        for leaf in leaf_parts(root, {"chair_back"}):
            dirs = leaf.box.axes / np.linalg.norm(leaf.box.axes, axis=0)
            up = dirs[:, np.argmax(np.abs(dirs[2]))]
            up = up * np.sign(up[2])
            assert abs(up[0]) < EXACT
            angle = math.degrees(math.atan2(up[1], up[2]))
            assert -EXACT < angle <= 15.0
        tilted += angle > 0.1
        upright += angle < EXACT
        if angle > 0.1:  # only the bottom rear edge is on the seat
            assert np.ptp(low[:, 1]) < EXACT
    assert tilted and upright


def test_chair_arms_are_mirror_images_resting_on_the_seat(tmp_path):
    found = 0
    for seed in range(30):
        root = loaded(tmp_path, "Chair", seed)
        index = [i for i, c in enumerate(root.children) if c.label == "chair_arm"]
        arms = [root.children[i] for i in index]
        if not arms:
            continue
        found += 1
        assert len(arms) == 2
        seat = corners(leaf_parts(root, {"seat_single_surface"}))
        cx = (seat[:, 0].min() + seat[:, 0].max()) / 2
        a, b = corners(arms[0].leaves()), corners(arms[1].leaves())
        mirrored = a.copy()
        mirrored[:, 0] = 2 * cx - mirrored[:, 0]
        assert same_points(mirrored, b)
        for arm in (a, b):
            assert abs(arm[:, 2].min() - seat[:, 2].max()) < EXACT
            assert seat[:, 0].min() - 0.05 <= arm[:, 0].min() and arm[:, 0].max() <= seat[:, 0].max() + 0.05
        assert a[:, 0].min() > cx and b[:, 0].max() < cx  # one on each side
        i, j = index
        assert {(i, j), (j, i)} <= {(e.a, e.b) for e in root.edges if e.kind == "REF_SYM"}
    assert found >= 5


def test_the_front_is_minus_y(tmp_path):
    """Doors and drawer fronts are in front of the cabinet body, the headboard behind the mattress."""
    fronts = beds = 0
    for seed in range(12):
        cabinet = loaded(tmp_path, "StorageFurniture", seed)
        body = corners(leaf_parts(cabinet, {"cabinet_frame"}))
        front = leaf_parts(cabinet, {"cabinet_door_surface", "drawer_front"})
        if front:
            fronts += 1
            assert abs(corners(front)[:, 1].max() - body[:, 1].min()) < EXACT
        bed = loaded(tmp_path, "Bed", seed)
        head = corners(leaf_parts(bed, {"headboard"}))
        mattress = corners(leaf_parts(bed, {"mattress"}))
        assert head[:, 1].min() >= mattress[:, 1].max() - EXACT
        beds += 1
    assert fronts >= 3 and beds


@pytest.mark.parametrize("category", CATEGORIES)
def test_parts_touch_and_never_interpenetrate(category):
    for seed in SEEDS:
        data = generate(category, seed, noise=0.0)
        found = leaves(data)
        names = [p for p, _ in found]
        graph: dict[str, set[str]] = {n: set() for n in names}
        for a, b in contacts(data, tol=EXACT):
            graph[a].add(b)
            graph[b].add(a)
        seen, todo = {names[0]}, [names[0]]
        while todo:
            for m in graph[todo.pop()] - seen:
                seen.add(m)
                todo.append(m)
        assert seen == set(names), f"{category} {seed}: {set(names) - seen} touch nothing connected"
        for i, (pa, a) in enumerate(found):
            for pb, b in found[i + 1 :]:
                assert separation(a, b) > -EXACT, (seed, pa, pb)


@pytest.mark.parametrize("category", CATEGORIES)
def test_adj_edges_are_the_touching_siblings(tmp_path, category):
    for seed in SEEDS:
        root = loaded(tmp_path, category, seed)
        for path, node in walk(root):
            adj = {(e.a, e.b) for e in node.edges if e.kind == "ADJ"}
            for i, a in enumerate(node.children):
                for j, b in enumerate(node.children):
                    if i == j:
                        continue
                    touching = any(separation(_twelve(x), _twelve(y)) <= EXACT for x in a.leaves() for y in b.leaves())
                    assert ((i, j) in adj) == touching, (seed, path, a.label, b.label)


def _twelve(p: Part) -> list[float]:
    """A loaded (Z-up) box back as 12 floats, for `separation` (which any frame suits)."""
    lengths = np.linalg.norm(p.box.axes, axis=0)
    d = p.box.axes / lengths
    return [*p.box.center, *lengths, *d[:, 0], *d[:, 1]]


def test_the_top_level_parts_that_touch_have_adj_edges(tmp_path):
    root = loaded(tmp_path, "Chair", 0)
    labels = [c.label for c in root.children]
    adj = {(labels[e.a], labels[e.b]) for e in root.edges if e.kind == "ADJ"}
    assert {("chair_back", "chair_seat"), ("chair_seat", "chair_base"), ("chair_base", "chair_seat")} <= adj
    assert ("chair_back", "chair_base") not in adj


@pytest.mark.parametrize("category", CATEGORIES)
def test_symmetry_edges_are_exact(tmp_path, category):
    kinds = set()
    for seed in SEEDS:
        root = loaded(tmp_path, category, seed)
        for _, node in walk(root):
            for e in node.edges:
                if e.kind == "ADJ":
                    continue
                kinds.add(e.kind)
                a, b = corners(node.children[e.a].leaves()), corners(node.children[e.b].leaves())
                ca, cb = a.mean(axis=0), b.mean(axis=0)
                if e.kind == "TRANS_SYM":
                    assert same_points(a + (cb - ca), b)
                    continue
                assert e.kind == "REF_SYM"
                mid = (ca + cb) / 2
                options = []
                for axes in ((0,), (1,), (0, 1)):  # mirrored across x, across y, or both
                    m = a.copy()
                    for k in axes:
                        m[:, k] = 2 * mid[k] - m[:, k]
                    options.append(same_points(m, b))
                assert any(options), (seed, node.label, e)
            # A row linked by TRANS_SYM (shelves, drawers, slats) is at equal steps along a line.
            row = sorted({i for e in node.edges if e.kind == "TRANS_SYM" for i in (e.a, e.b)})
            if len(row) > 2:
                centers = np.array([corners(node.children[i].leaves()).mean(axis=0) for i in row])
                steps = np.diff(centers[np.lexsort(centers.T[::-1])], axis=0)
                assert np.allclose(steps, steps[0], rtol=0, atol=EXACT), (seed, node.label)
    assert "REF_SYM" in kinds
    assert category not in ("Chair", "StorageFurniture") or "TRANS_SYM" in kinds


# ── noise ────────────────────────────────────────────────────────────────────────────────────


@pytest.mark.parametrize("category", CATEGORIES)
def test_noise_perturbs_every_box_a_little(category):
    noise = 0.003
    for seed in range(4):
        exact, noisy = leaves(generate(category, seed, noise=0.0)), leaves(generate(category, seed, noise=noise))
        assert [p for p, _ in exact] == [p for p, _ in noisy]  # the same parts
        pts = np.concatenate([_corners12(b) for _, b in exact])
        sigma = noise * float(np.ptp(pts, axis=0).max())
        moves = []
        for (path, a), (_, b) in zip(exact, noisy, strict=True):
            a, b = np.array(a), np.array(b)
            move = np.abs(b[:3] - a[:3])
            assert move.max() <= 3 * sigma + 1e-12, path
            assert np.all(np.abs(b[3:6] / a[3:6] - 1) <= 3 * noise + 1e-12), path
            # The turn from the exact box's orientation to the noisy one's.
            ra, rb = _rotation(a), _rotation(b)
            cos = (np.trace(rb @ ra.T) - 1) / 2
            turn = math.degrees(math.acos(min(1.0, max(-1.0, cos))))
            assert 0 < turn <= noise * 300 + 1e-6, path
            moves.append(move)
        mean = float(np.mean(moves))
        assert 0.3 * sigma < mean < 1.5 * sigma  # |N(0, σ)| averages 0.8 σ
        # Contacts are near, not exact: the shape is still within a few mm of the floor.
        size = sigma / noise
        noisy_low = np.concatenate([_corners12(b) for _, b in noisy])[:, 1].min()
        assert abs(pts[:, 1].min()) < EXACT
        assert 0 < abs(noisy_low) < 3 * sigma + math.radians(noise * 300) * size / 2


def _rotation(b: np.ndarray) -> np.ndarray:
    d1, d2 = b[6:9] / np.linalg.norm(b[6:9]), b[9:12] / np.linalg.norm(b[9:12])
    return np.stack([d1, d2, np.cross(d1, d2)], axis=1)


def _corners12(b) -> np.ndarray:
    b = np.array(b)
    r = _rotation(b) * b[3:6]
    signs = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    return b[:3] + signs @ r.T


def test_noisy_legs_are_near_their_exact_places(tmp_path):
    """At the default noise the legs are off by millimetres, like the real StructureNet chair's."""
    for seed in range(4):
        exact = leaf_parts(loaded(tmp_path, "Chair", seed), {"leg"})
        noisy = leaf_parts(loaded(tmp_path, "Chair", seed, noise=0.003), {"leg"})
        for a, b in zip(exact, noisy, strict=True):
            d = np.abs(a.box.corners() - b.box.corners()).max()
            assert 1e-5 < d < 0.02
            assert abs(b.box.corners()[:, 2].min()) < 0.02


# ── the helpers, and the extractor on the shapes ─────────────────────────────────────────────


def test_separation_and_contacts_on_known_boxes():
    unit = [0, 0, 0, 1, 1, 1, 1, 0, 0, 0, 1, 0]
    assert separation(unit, [1, 0, 0, 1, 1, 1, 1, 0, 0, 0, 1, 0]) == pytest.approx(0, abs=1e-12)  # face to face
    assert separation(unit, [1.001, 0, 0, 1, 1, 1, 1, 0, 0, 0, 1, 0]) == pytest.approx(0.001)
    assert separation(unit, [0.5, 0, 0, 1, 1, 1, 1, 0, 0, 0, 1, 0]) == pytest.approx(-0.5)
    c = math.sqrt(0.5)
    # A cube turned 45° about z, its edge 0.01 from the unit cube's face (the corner at x = 0.5 + 0.01).
    turned = [0.51 + c, 0, 0, 1, 1, 1, c, c, 0, -c, c, 0]
    assert separation(unit, turned) == pytest.approx(0.01)
    data = {
        "label": "r",
        "children": [
            {"label": "a", "box": unit},
            {"label": "a", "box": [1, 0, 0, 1, 1, 1, 1, 0, 0, 0, 1, 0]},
            {"label": "b", "box": turned},
        ],
    }
    assert [p for p, _ in leaves(data)] == ["r/a#0", "r/a#1", "r/b"]
    assert contacts(data) == [("r/a#0", "r/a#1"), ("r/a#1", "r/b")]
    assert contacts(data, tol=0.02) == [("r/a#0", "r/a#1"), ("r/a#0", "r/b"), ("r/a#1", "r/b")]


def test_exact_legs_extract_as_one_leg_and_mirrors(tmp_path):
    for seed in range(3):
        exact = tmp_path / f"exact_{seed}.json"
        exact.write_text(json.dumps(generate("Chair", seed, noise=0.0)))
        e = build(load(exact), "chair")
        assert e.compacted >= 3  # at least the legs: one box and mirrors
        noisy = tmp_path / f"noisy_{seed}.json"
        noisy.write_text(json.dumps(generate("Chair", seed)))
        assert build(load(noisy), "chair").leaves == e.leaves  # the same parts, millimetres off
