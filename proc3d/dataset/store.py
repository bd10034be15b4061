"""The content-addressed store under OUT/cache: each stage's result for one item, named by a hash
of everything it depends on (its inputs, the settings that shape it, the stage's version).

A rerun finds what is there and computes only what is missing or changed. Only the driver writes
here (workers return their results to it), so a cluster's workers need no shared disk, and each
file is written whole (proc3d.output): a killed run leaves results or nothing, never half a file.
"""

from __future__ import annotations

import hashlib
import json
import os
from typing import Any

from proc3d.output import make_folders, write_output


def key(*parts: Any) -> str:
    """A stable hash of JSON-able parts (dicts by sorted keys, floats by repr)."""
    blob = json.dumps(parts, sort_keys=True, ensure_ascii=False, separators=(",", ":"))
    return hashlib.sha256(blob.encode("utf-8", "surrogatepass")).hexdigest()


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def dumps(value: Any) -> str:
    """The one JSON spelling of every file the pipeline writes: sorted keys, UTF-8, no spaces."""
    return json.dumps(value, sort_keys=True, ensure_ascii=False, separators=(",", ":"))


class Store:
    def __init__(self, root: str) -> None:
        self.root = os.path.join(root, "cache")

    def path(self, stage: str, k: str, ext: str = ".json") -> str:
        return os.path.join(self.root, stage, k[:2], k + ext)

    def relpath(self, stage: str, k: str, ext: str = ".json") -> str:
        """The path from OUT, as the exported rows name it (with /, on every system)."""
        return "/".join(("cache", stage, k[:2], k + ext))

    def has(self, stage: str, k: str, ext: str = ".json") -> bool:
        return os.path.isfile(self.path(stage, k, ext))

    def get(self, stage: str, k: str) -> Any | None:
        """The stored JSON result, or None if there is none (or it cannot be read: then it is
        computed again, as if missing)."""
        try:
            with open(self.path(stage, k), encoding="utf-8") as fh:
                return json.load(fh)
        except (OSError, ValueError):
            return None

    def put(self, stage: str, k: str, value: Any) -> None:
        self.put_bytes(stage, k, (dumps(value) + "\n").encode("utf-8"), ".json")

    def get_bytes(self, stage: str, k: str, ext: str) -> bytes | None:
        try:
            with open(self.path(stage, k, ext), "rb") as fh:
                return fh.read()
        except OSError:
            return None

    def put_bytes(self, stage: str, k: str, data: bytes, ext: str) -> None:
        path = self.path(stage, k, ext)
        make_folders(os.path.dirname(path))
        write_output(path, data)
