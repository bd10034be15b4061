"""Part hierarchies for the extraction tests: generated from PartNet's label lists
(proc3d/extract/part_semantics, from ../shared/data/structurenet), with random boxes and
rotations, in StructureNet's JSON format (Y-up, 12-float boxes)."""

from __future__ import annotations

import json
import pathlib

import numpy as np

from proc3d.extract.labels import label_tree

DATA = pathlib.Path(__file__).resolve().parent / "data" / "structurenet"  # copied from ../shared/data
CATEGORIES = ("Chair", "Table", "Bed", "StorageFurniture", "TrashCan")


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 2] = -q[:, 2]
    return q


def box(rng: np.random.Generator) -> list[float]:
    r = random_rotation(rng)
    center = rng.uniform(-1, 1, 3)
    lengths = rng.uniform(0.02, 0.8, 3)
    return [*center, *lengths, *r[:, 0], *r[:, 1]]


def hierarchy(category: str, seed: int, max_depth: int = 6) -> dict[str, object]:
    rng = np.random.default_rng(seed)
    tree = label_tree(category)
    root = min(tree, key=len)

    def node(path: str, depth: int) -> dict[str, object]:
        label = path.rpartition("/")[2]
        kids = tree.get(path, [])
        if not kids or depth >= max_depth:
            return {"id": 0, "label": label, "box": box(rng)}
        chosen = [k for k in kids if rng.random() < 0.6] or [kids[0]]
        out: list[dict[str, object]] = []
        for k in chosen:
            for _ in range(int(rng.integers(1, 4))):  # repeated labels: siblings to merge
                out.append(node(k, depth + 1))
        return {"id": 0, "label": label, "box": box(rng), "children": out}

    return node(root, 0)


def deep(depth: int, seed: int) -> dict[str, object]:
    rng = np.random.default_rng(seed)
    leaf: dict[str, object] = {"id": 0, "label": "leaf", "box": box(rng)}
    for i in range(depth):
        leaf = {
            "id": 0,
            "label": f"level_{i}",
            "box": box(rng),
            "children": [leaf, {"id": 0, "label": "side", "box": box(rng)}],
        }
    return leaf


def symmetric_legs() -> dict[str, object]:
    """Four legs exactly mirrored across the seat's centre planes, with StructureNet symmetry edges."""
    legs = []
    for sx in (-1, 1):
        for sz in (-1, 1):
            legs.append(
                {
                    "id": 0,
                    "label": "leg",
                    "box": [0.25 * sx + 0.1, 0.2, 0.2 * sz - 0.3, 0.05, 0.4, 0.05, 1, 0, 0, 0, 1, 0],
                }
            )
    edges = [{"part_a": a, "part_b": b, "type": "REF_SYM", "params": []} for a in range(4) for b in range(4) if a != b]
    base = {
        "id": 0,
        "label": "regular_leg_base",
        "box": [0.1, 0.2, -0.3, 0.6, 0.4, 0.5, 1, 0, 0, 0, 1, 0],
        "children": legs,
        "edges": edges,
    }
    seat = {"id": 0, "label": "chair_seat", "box": [0.1, 0.45, -0.3, 0.6, 0.05, 0.5, 1, 0, 0, 0, 1, 0]}
    return {"id": 0, "label": "chair", "box": [0, 0, 0, 1, 1, 1, 1, 0, 0, 0, 1, 0], "children": [seat, base]}


def write(path: pathlib.Path, data: object) -> pathlib.Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))
    return path
