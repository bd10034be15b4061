"""The train/test split: deterministic, stratified by category, by shape.

Every item and pair of one source shape goes to the same side, so a test instruction never
describes a shape the model was trained on under another setting. Within a category the shapes are
ordered by a hash of (seed, shape id) and the first round(n × test) go to test. A category too
small to give a test shape of its own (n × test under one half: fewer than 5 shapes at 10%) is
pooled with the other small ones, and the pool is split the same way, so a corpus of one-off
programs (each its own category) still gets its tenth of test shapes. The order depends on nothing
but the ids, so adding shapes moves few others.
"""

from __future__ import annotations

import hashlib
import math

POOLED = "\0small categories"


def split(shapes: dict[str, str], test: float, seed: int = 0) -> dict[str, str]:
    """shape id -> "train" or "test", for shapes given as shape id -> category."""
    by_category: dict[str, list[str]] = {}
    for shape, cat in shapes.items():
        by_category.setdefault(cat, []).append(shape)
    strata: dict[str, list[str]] = {}
    for cat, members in by_category.items():
        strata.setdefault(cat if len(members) * test >= 0.5 else POOLED, []).extend(members)
    out: dict[str, str] = {}
    for members in strata.values():
        order = sorted(members, key=lambda s: (hashlib.sha256(f"{seed}\0{s}".encode()).hexdigest(), s))
        k = min(len(order) - 1, math.floor(len(order) * test + 0.5)) if test > 0 else 0
        for i, shape in enumerate(order):
            out[shape] = "test" if i < k else "train"
    return out
