"""Part hierarchies, read from the three kinds of input `pcgc extract` takes, in one shape:
a tree of labelled parts whose leaves carry an oriented box, in Z-up coordinates.

- StructureNet hierarchy JSON: the boxes are given (12 floats: centre, full edge lengths along
  dir1, dir2, dir3, then dir1 and dir2; dir3 = normalize(cross(dir1, dir2))).
- PartNet shape folders: `result_after_merging.json` and `objs/*.obj`; each leaf's box is fitted
  to its mesh vertices (`boxes.fit`).
- Any part-segmented mesh file trimesh loads with one named geometry per part (glTF, OBJ groups):
  one level of parts under a root named after the file.

PartNet and StructureNet are Y-up; (x, y, z) becomes (x, -z, y). Errors a file can cause are
`ExtractError`s with a reason, reported per file by the batch; a degenerate part gets a fallback
box and a note.
"""

from __future__ import annotations

import json
import os
import pathlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from proc3d.extract import boxes

Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


class ExtractError(Exception):
    """A file that cannot be extracted, with the reason the batch summary shows."""


@dataclass
class Edge:
    kind: str  # ADJ, ROT_SYM, TRANS_SYM or REF_SYM
    a: int
    b: int


@dataclass
class Part:
    label: str
    box: boxes.Box | None = None  # leaves only
    children: list[Part] = field(default_factory=list)
    edges: list[Edge] = field(default_factory=list)

    def leaves(self) -> list[Part]:
        if not self.children:
            return [self]
        return [leaf for c in self.children for leaf in c.leaves()]

    def depth(self) -> int:
        return 1 + max((c.depth() for c in self.children), default=0)


@dataclass
class Hierarchy:
    root: Part
    source: str
    notes: list[str] = field(default_factory=list)  # fallbacks taken (degenerate parts)


# ── StructureNet ─────────────────────────────────────────────────────────────────────────────


def load_structurenet(path: str | os.PathLike[str]) -> Hierarchy:
    data = _read_json(path)
    seen: set[int] = set()
    notes: list[str] = []
    root = _structurenet_node(data, seen, "root", notes)
    return Hierarchy(root, str(path), notes)


def _node(node: Any, seen: set[int], where: str, key: str) -> tuple[str, list[Any]]:
    """A node's label (under `key`) and children, checked: the same for every input format."""
    if not isinstance(node, dict):
        raise ExtractError(f"{where}: a node must be an object, got {type(node).__name__}")
    if id(node) in seen:
        raise ExtractError(f"{where}: the hierarchy has a cycle")
    seen.add(id(node))
    label = node.get(key)
    if not isinstance(label, str) or not label:
        raise ExtractError(f"{where}: a node needs a '{key}'")
    children = node.get("children") or []
    if not isinstance(children, list):
        raise ExtractError(f"{where}/{label}: 'children' must be a list")
    return label, children


def _structurenet_node(node: Any, seen: set[int], where: str, notes: list[str]) -> Part:
    label, children = _node(node, seen, where, "label")
    part = Part(label)
    part.children = [_structurenet_node(c, seen, f"{where}/{label}", notes) for c in children]
    for e in node.get("edges") or []:
        try:
            part.edges.append(Edge(str(e["type"]), int(e["part_a"]), int(e["part_b"])))
        except (KeyError, TypeError, ValueError):
            raise ExtractError(f"{where}/{label}: a malformed edge {e!r}") from None
    if not part.children:
        box = node.get("box")
        if not (isinstance(box, list) and len(box) == 12 and all(isinstance(x, int | float) for x in box)):
            raise ExtractError(f"{where}/{label}: a leaf needs a 'box' of 12 numbers")
        numbers = [float(x) for x in box]
        problem = boxes.degenerate(numbers)
        if problem:
            raise ExtractError(f"{where}/{label}: a degenerate box: {problem}")
        if min(numbers[3:6]) <= 0:
            notes.append(f"{where}/{label}: flat: thickened to 1 mm")
            numbers[3:6] = [max(x, 1e-3) for x in numbers[3:6]]
        part.box = boxes.from_structurenet(numbers).transformed(Y_UP_TO_Z_UP)
    return part


# ── PartNet ──────────────────────────────────────────────────────────────────────────────────


def load_partnet(folder: str | os.PathLike[str]) -> Hierarchy:
    root_dir = pathlib.Path(folder)
    data = _read_json(root_dir / "result_after_merging.json")
    if isinstance(data, list):
        if len(data) != 1:
            raise ExtractError("result_after_merging.json must hold one root node")
        data = data[0]
    notes: list[str] = []
    root = _partnet_node(data, root_dir / "objs", set(), "root", notes)
    return Hierarchy(root, str(folder), notes)


def _partnet_node(node: Any, objs: pathlib.Path, seen: set[int], where: str, notes: list[str]) -> Part:
    label, children = _node(node, seen, where, "name")
    part = Part(label)
    part.children = [_partnet_node(c, objs, seen, f"{where}/{label}", notes) for c in children]
    if not part.children:
        names = node.get("objs") or []
        points = [_obj_vertices(objs / f"{n}.obj", f"{where}/{label}") for n in names]
        if not points:
            raise ExtractError(f"{where}/{label}: a leaf lists no obj files")
        box, note = boxes.fit(np.concatenate(points) @ Y_UP_TO_Z_UP.T)
        if note:
            notes.append(f"{where}/{label}: {note}")
        part.box = box
    return part


def _obj_vertices(path: pathlib.Path, where: str) -> np.ndarray[Any, Any]:
    """The `v` lines of an OBJ file (all the box fit needs; faces are not read)."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as err:
        raise ExtractError(f"{where}: cannot read {path.name}: {err.strerror}") from None
    rows = [line.split()[1:4] for line in text.splitlines() if line.startswith("v ")]
    try:
        return np.array(rows, dtype=np.float64).reshape(-1, 3)
    except ValueError:
        raise ExtractError(f"{where}: {path.name} has a malformed vertex line") from None


# ── segmented mesh files ─────────────────────────────────────────────────────────────────────


def load_mesh_parts(path: str | os.PathLike[str]) -> Hierarchy:
    """One part per named geometry of a scene trimesh loads; its world vertices fit the box.
    glTF is Y-up like PartNet; other formats are taken as Z-up."""
    from proc3d.diagnostics import Source
    from proc3d.optional import require

    p = pathlib.Path(path)
    trimesh = require("trimesh", f"reading {p.name}", source=Source("", str(p)))
    try:
        scene: Any = trimesh.load(str(p), force="scene")
    except Exception as err:  # trimesh raises many types for bad files
        raise ExtractError(f"trimesh cannot read it: {err}") from None
    y_up = p.suffix.lower() in (".gltf", ".glb")
    root = Part(_label(p.stem))
    notes: list[str] = []
    for node_name in sorted(scene.graph.nodes_geometry):
        transform, geom_name = scene.graph[node_name]
        geom = scene.geometry[geom_name]
        verts = np.asarray(geom.vertices, dtype=np.float64)
        if not len(verts):
            continue
        world = verts @ np.asarray(transform)[:3, :3].T + np.asarray(transform)[:3, 3]
        if y_up:
            world = world @ Y_UP_TO_Z_UP.T
        box, note = boxes.fit(world)
        if note:
            notes.append(f"{node_name}: {note}")
        root.children.append(Part(_label(str(node_name)), box))
    if not root.children:
        raise ExtractError("the file has no named parts with vertices")
    return Hierarchy(root, str(p), notes)


def _label(name: str) -> str:
    # Mesh node names carry numbering ("leg.001", "leg_2"): the label is the name without it.
    base = name.split(".")[0]
    stripped = base.rstrip("0123456789").rstrip("_- ") or base
    return stripped


# ── dispatch ─────────────────────────────────────────────────────────────────────────────────


def load(path: str | os.PathLike[str]) -> Hierarchy:
    p = pathlib.Path(path)
    if p.is_dir():
        if not (p / "result_after_merging.json").exists():
            raise ExtractError("a folder must be a PartNet shape (result_after_merging.json and objs/)")
        return load_partnet(p)
    if p.suffix.lower() == ".json":
        return load_structurenet(p)
    return load_mesh_parts(p)


def _read_json(path: str | os.PathLike[str]) -> Any:
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except OSError as err:
        raise ExtractError(f"cannot read {pathlib.Path(path).name}: {err.strerror}") from None
    except json.JSONDecodeError as err:
        raise ExtractError(f"malformed JSON at line {err.lineno}, column {err.colno}: {err.msg}") from None
    except UnicodeDecodeError:
        raise ExtractError("not a UTF-8 text file") from None
