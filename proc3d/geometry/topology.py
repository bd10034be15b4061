"""Topology reuse: the arrays that do not change when only sizes and positions do.

A live edit that moves a slider mostly changes vertex positions, not which vertex connects to
which. These caches let a kernel hand back the *same* face arrays (the same objects) for the same
topology, and let join, realize and labelling reuse their previous results when their inputs'
face arrays are the same objects as last time: an edit then costs a few array operations on
vertices instead of rebuilding meshes. Each cache holds strong references to the arrays in its
keys, so an `id()` in a key cannot be reused by another array while the entry lives.

Every cache is bounded by the bytes it holds as well as by its number of entries: a process that
evaluates many large programs one after another (a batch, the editor, the fuzzer) must not keep
gigabytes of old topology alive. An entry bigger than a quarter of the budget is not kept at all.
"""

from __future__ import annotations

import functools
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any, ParamSpec, TypeVar

T = TypeVar("T")
P = ParamSpec("P")

DEFAULT_BYTES = 64 * 1024 * 1024  # per cache; a dozen caches stay well under a gigabyte together


def nbytes(x: object) -> int:
    """The bytes of the numpy arrays in `x` (an array, or tuples, lists and meshes of them)."""
    if hasattr(x, "nbytes"):
        return int(x.nbytes)
    if isinstance(x, tuple | list):
        return sum(nbytes(i) for i in x)
    inner = getattr(x, "__dict__", None) or {}
    return sum(nbytes(v) for v in inner.values())


class _Bounded:
    """LRU entries with a count and a byte budget."""

    def __init__(self, size: int, max_bytes: int) -> None:
        self.size = size
        self.max_bytes = max_bytes
        self.held = 0
        self.entries: OrderedDict[Hashable, tuple[Any, int]] = OrderedDict()

    def lookup(self, key: Hashable) -> Any:
        hit = self.entries.get(key)
        if hit is None:
            return None
        self.entries.move_to_end(key)
        return hit[0]

    def store(self, key: Hashable, entry: Any) -> None:
        cost = nbytes(entry)
        if cost > self.max_bytes // 4:
            return  # too big to keep: recomputed when asked again
        self.entries[key] = (entry, cost)
        self.held += cost
        while len(self.entries) > self.size or self.held > self.max_bytes:
            _, (_, freed) = self.entries.popitem(last=False)
            self.held -= freed


class IdentityCache:
    """A small LRU map from the identities of some objects (plus plain values) to a result."""

    def __init__(self, size: int = 256, max_bytes: int = DEFAULT_BYTES) -> None:
        self._cache = _Bounded(size, max_bytes)

    def get(self, objects: tuple[Any, ...], extra: Hashable, make: Callable[[], T]) -> T:
        key = (tuple(id(o) for o in objects), extra)
        hit = self._cache.lookup(key)
        if hit is not None:
            return hit[1]  # type: ignore[no-any-return]
        value = make()
        self._cache.store(key, (objects, value))  # keep the key's objects alive with the entry
        return value


class ValueCache:
    """Interns arrays by content: equal topology built twice becomes the same objects."""

    def __init__(self, size: int = 1024, max_bytes: int = DEFAULT_BYTES) -> None:
        self._cache = _Bounded(size, max_bytes)

    def intern(self, arrays: tuple[Any, ...]) -> tuple[Any, ...]:
        if nbytes(arrays) > self._cache.max_bytes // 8:
            return arrays  # the key would copy every byte: not worth it for one this large
        key = tuple((a.dtype.str, a.shape, a.tobytes()) for a in arrays)
        hit = self._cache.lookup(key)
        if hit is not None:
            return hit  # type: ignore[no-any-return]
        self._cache.store(key, arrays)
        return arrays


def bounded_cache(size: int = 1024, max_bytes: int = DEFAULT_BYTES) -> Callable[[Callable[P, T]], Callable[P, T]]:
    """functools.lru_cache for functions of plain hashable arguments that return arrays, bounded by
    the bytes it keeps as well as by `size` (lru_cache counts entries only: 512 unit grids of a
    million vertices each would hold 50 GB)."""

    def wrap(fn: Callable[P, T]) -> Callable[P, T]:
        cache = _Bounded(size, max_bytes)

        @functools.wraps(fn)
        def cached(*args: P.args, **kwargs: P.kwargs) -> T:
            key = (args, tuple(sorted(kwargs.items())))
            hit = cache.lookup(key)
            if hit is not None:
                return hit  # type: ignore[no-any-return]
            value = fn(*args, **kwargs)
            cache.store(key, value)
            return value

        return cached

    return wrap
