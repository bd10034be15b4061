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
    shown: str  # its path below SRC (a file given itself: its name), as extracted programs name it


def find(paths: list[str], out: str | None = None) -> list[Source]:
    """Every source under `paths`, in order; none from inside `out` (an OUT within SRC holds the
    store's .json files, which are no sources)."""
    found: list[Source] = []
    seen: set[str] = set()
    skip = os.path.realpath(out) if out else None
    for arg in paths:
        root = pathlib.Path(arg)
        for p in _walk(root, skip) if root.is_dir() else iter([root]):
            # A PartNet shape folder given itself is named by its folder, as a file by its name.
            below = (
                p.relative_to(root).as_posix()
                if root.is_dir() and p != root
                else os.path.basename(os.path.abspath(root))
            )
            rel = pathlib.PurePosixPath(below)
            shown = "".join(c for c in rel.as_posix() if c.isprintable()) or "shape"
            base = (rel.with_suffix("") if p.is_file() else rel).as_posix()
            name = "".join(c for c in base if c.isprintable()) or "shape"
            ident, n = name, 1
            while ident in seen:  # the same stem under two SRCs, or chair.pcg beside chair.json
                n += 1
                ident = f"{name}~{n}"
            seen.add(ident)
            found.append(Source(ident, str(p), p.suffix == ".pcg", shown))
    return found


def _walk(root: pathlib.Path, skip: str | None) -> Iterator[pathlib.Path]:
    for dirpath, dirnames, filenames in os.walk(root):
        here = pathlib.Path(dirpath)
        if skip is not None and os.path.realpath(here) == skip:
            dirnames.clear()
            continue
        if "result_after_merging.json" in filenames:
            dirnames.clear()  # a PartNet shape: its objs/ are its parts, not sources
            yield here
            continue
        dirnames.sort()
        for f in sorted(filenames):
            # Regular files only: a FIFO named chair.pcg would block the read forever.
            if f.lower().endswith(SUFFIXES) and (here / f).is_file():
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
