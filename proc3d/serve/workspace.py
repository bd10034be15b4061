"""What the editor may touch: the one file it was opened on, or the `.pcg` files directly in its folder.

A name from the page is a bare file name. It is resolved to a real path and refused unless that
path is the opened file or sits directly in the opened folder, so `..`, absolute paths and symlinks
that lead out never reach the disk (PCG701).
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass

from proc3d.diagnostics import PCGError
from proc3d.serve.errors import serve_error

SUFFIX = ".pcg"


@dataclass(frozen=True)
class Workspace:
    folder: str  # real path of the folder the files are in
    file: str | None  # the one file's name in file mode; None in folder mode

    @property
    def id(self) -> str:
        """A stable name for what is open, so the page keeps each workspace's drafts apart."""
        return hashlib.sha256(f"{self.folder}\0{self.file or ''}".encode("utf-8", "surrogateescape")).hexdigest()[:16]

    @staticmethod
    def open(path: str) -> Workspace:
        """A folder, a file, or a file that does not exist yet (its folder must)."""
        if os.path.isdir(path):
            return Workspace(os.path.realpath(path), None)
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise _refused(path, f"the folder '{os.path.dirname(path) or '.'}' does not exist", "create it first")
        if os.path.exists(path) and not os.path.isfile(os.path.realpath(path)):
            raise _refused(path, "it is not a regular file", "open a .pcg file or a folder of them")
        if not path.endswith(SUFFIX):
            raise _refused(path, f"the editor opens {SUFFIX} files", "open a .pcg file or a folder of them")
        return Workspace(os.path.realpath(folder), os.path.basename(path))

    @property
    def mode(self) -> str:
        return "folder" if self.file is None else "file"

    def names(self) -> list[str]:
        if self.file is not None:
            return [self.file]
        found = []
        for entry in os.scandir(self.folder):
            if entry.name.endswith(SUFFIX) and self._inside(entry.name):
                found.append(entry.name)
        return sorted(found)

    def resolve(self, name: object) -> str:
        """The real path of `name`, or PCG701 when the page may not touch it."""
        if not isinstance(name, str) or not name:
            raise _refused(str(name), "a file name must be a non-empty string", self._hint())
        if self.file is not None and name != self.file:
            raise _refused(name, f"only '{self.file}' is open", self._hint())
        if name != os.path.basename(name) or name in (".", "..") or "\\" in name or "\0" in name:
            raise _refused(name, "a path is not a file name here", self._hint())
        if not name.endswith(SUFFIX):
            raise _refused(name, f"only {SUFFIX} files can be opened", self._hint())
        if not self._inside(name):
            raise _refused(name, "it leads out of the opened folder", self._hint())
        return os.path.join(self.folder, name)

    def _inside(self, name: str) -> bool:
        path = os.path.join(self.folder, name)
        real = os.path.realpath(path)
        if os.path.dirname(real) != self.folder or not real.endswith(SUFFIX):  # a symlink elsewhere, or to a non-.pcg
            return False
        return not os.path.exists(real) or os.path.isfile(real)

    def _hint(self) -> str:
        listing = ", ".join(self.names()[:8]) or "none yet"
        return f"the files this editor serves: {listing}"


def _refused(name: str, why: str, hint: str) -> PCGError:
    return serve_error("PCG701", f"cannot open '{name}': {why}", hint)
