"""PartNet's label trees (part_semantics/<Category>.txt, from StructureNet, MIT licence: LICENSE
there), read to tell a hierarchy's labels that PartNet does not have from those it does."""

from __future__ import annotations

import functools
import pathlib

FOLDER = pathlib.Path(__file__).resolve().parent / "part_semantics"
FILES = {
    "chair": "Chair",
    "table": "Table",
    "bed": "Bed",
    "storage_furniture": "StorageFurniture",
    "trash_can": "TrashCan",
    "pot": "Vase",
}


@functools.cache
def label_tree(category: str) -> dict[str, list[str]]:
    """path -> child paths, from the `id path type` lines of <category>.txt (Chair, Table, ...)."""
    children: dict[str, list[str]] = {}
    for line in (FOLDER / f"{category}.txt").read_text(encoding="utf-8").splitlines():
        parts = line.split()
        if len(parts) < 3:
            continue
        path = parts[1]
        children.setdefault(path, [])
        parent = path.rpartition("/")[0]
        if parent:
            children.setdefault(parent, []).append(path)
    return children


@functools.cache
def known_labels(root_label: str) -> frozenset[str] | None:
    """Every label PartNet uses under a root label (chair, table, ...), or None for a root it has no list for."""
    name = FILES.get(root_label.strip().lower())
    if name is None:
        return None
    return frozenset(path.rpartition("/")[2] for path in label_tree(name))
