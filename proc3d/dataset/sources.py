"""What SRC holds: .pcg programs, and every input `pcgc extract` reads (StructureNet .json files,
PartNet shape folders, part-segmented .glb/.gltf/.obj meshes), each one source shape with an id
(its path below SRC, without the suffix) and a hash of its content (a folder: of every file in it).
"""

from __future__ import annotations

import hashlib
import os
import pathlib
from collections.abc import Iterator
from dataclasses import dataclass

from proc3d.extract.batch import MESH_SUFFIXES

SUFFIXES = (".pcg", ".json", *MESH_SUFFIXES)


@dataclass(frozen=True)
class Source:
    id: str
    path: str
    program: bool  # a .pcg file (else an extraction input)


def find(paths: list[str]) -> list[Source]:
    found: list[Source] = []
    seen: set[str] = set()
    for arg in paths:
        root = pathlib.Path(arg)
        for p in _walk(root) if root.is_dir() else iter([root]):
            rel = p.relative_to(root) if root.is_dir() else pathlib.Path(p.name)
            base = (rel.with_suffix("") if p.is_file() else rel).as_posix()
            name = "".join(c for c in base if c.isprintable()) or "shape"
            ident, n = name, 1
            while ident in seen:  # the same stem under two SRCs, or chair.pcg beside chair.json
                n += 1
                ident = f"{name}~{n}"
            seen.add(ident)
            found.append(Source(ident, str(p), p.suffix == ".pcg"))
    return found


def _walk(root: pathlib.Path) -> Iterator[pathlib.Path]:
    for dirpath, dirnames, filenames in os.walk(root):
        here = pathlib.Path(dirpath)
        if "result_after_merging.json" in filenames:
            dirnames.clear()  # a PartNet shape: its objs/ are its parts, not sources
            yield here
            continue
        dirnames.sort()
        for f in sorted(filenames):
            if f.lower().endswith(SUFFIXES):
                yield here / f


def content_hash(path: str) -> str:
    """The hash of a file's bytes, or of a folder's files (names and bytes); OSError if unreadable."""
    h = hashlib.sha256()
    p = pathlib.Path(path)
    files = sorted(q for q in p.rglob("*") if q.is_file()) if p.is_dir() else [p]
    for f in files:
        h.update(f.relative_to(p).as_posix().encode() if p.is_dir() else b"")
        h.update(b"\0")
        with open(f, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
        h.update(b"\0")
    return h.hexdigest()
