"""The train/test split: deterministic, stratified by category, by shape.

Every item and pair of one source shape goes to the same side, so a test instruction never
describes a shape the model was trained on under another setting. Within each category the shapes
are ordered by a hash of (seed, shape id) and the first round(n × test) go to test, at least one
when the category has two shapes or more, and never all of them. The order depends on nothing but
the ids, so adding shapes moves few others.
"""

from __future__ import annotations

import hashlib
import math


def split(shapes: dict[str, str], test: float, seed: int = 0) -> dict[str, str]:
    """shape id -> "train" or "test", for shapes given as shape id -> category."""
    by_category: dict[str, list[str]] = {}
    for shape, cat in shapes.items():
        by_category.setdefault(cat, []).append(shape)
    out: dict[str, str] = {}
    for members in by_category.values():
        order = sorted(members, key=lambda s: (hashlib.sha256(f"{seed}\0{s}".encode()).hexdigest(), s))
        n = len(order)
        k = 0 if n < 2 or test <= 0 else min(n - 1, max(1, math.floor(n * test + 0.5)))
        for i, shape in enumerate(order):
            out[shape] = "test" if i < k else "train"
    return out
