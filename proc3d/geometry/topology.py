"""Topology reuse: the arrays that do not change when only sizes and positions do.

A live edit that moves a slider mostly changes vertex positions, not which vertex connects to
which. These caches let a kernel hand back the *same* face arrays (the same objects) for the same
topology, and let join, realize and labelling reuse their previous results when their inputs'
face arrays are the same objects as last time: an edit then costs a few array operations on
vertices instead of rebuilding meshes. Each cache holds strong references to the arrays in its
keys, so an `id()` in a key cannot be reused by another array while the entry lives.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any, TypeVar

T = TypeVar("T")


class IdentityCache:
    """A small LRU map from the identities of some objects (plus plain values) to a result."""

    def __init__(self, size: int = 256) -> None:
        self.size = size
        self.entries: OrderedDict[Hashable, tuple[tuple[Any, ...], Any]] = OrderedDict()

    def get(self, objects: tuple[Any, ...], extra: Hashable, make: Callable[[], T]) -> T:
        key = (tuple(id(o) for o in objects), extra)
        hit = self.entries.get(key)
        if hit is not None:
            self.entries.move_to_end(key)
            return hit[1]  # type: ignore[no-any-return]
        value = make()
        self.entries[key] = (objects, value)  # keep the key's objects alive with the entry
        if len(self.entries) > self.size:
            self.entries.popitem(last=False)
        return value


class ValueCache:
    """Interns arrays by content: equal topology built twice becomes the same objects."""

    def __init__(self, size: int = 1024) -> None:
        self.size = size
        self.entries: OrderedDict[Hashable, Any] = OrderedDict()

    def intern(self, arrays: tuple[Any, ...]) -> tuple[Any, ...]:
        key = tuple((a.dtype.str, a.shape, a.tobytes()) for a in arrays)
        hit = self.entries.get(key)
        if hit is not None:
            self.entries.move_to_end(key)
            return hit  # type: ignore[no-any-return]
        self.entries[key] = arrays
        if len(self.entries) > self.size:
            self.entries.popitem(last=False)
        return arrays
