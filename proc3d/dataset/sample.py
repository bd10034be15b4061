"""Parameter settings of a program: its defaults, then N-1 draws within each slider's range.

A draw is seeded by the program's text and its number, so the same program always gives the same
settings, whoever draws them. Numbers are rounded to about a hundredth of their range, which keeps
the sampled programs as short to read (and to tokenize) as hand-written ones.
"""

from __future__ import annotations

import math
import random

from proc3d.dataset.store import key
from proc3d.ir.core import ParamSpec, Value

FLIP = 0.25  # chance that a checkbox is flipped: most draws keep every part, some leave one out


def settings(params: list[ParamSpec], text: str, count: int, seed: int = 0) -> list[dict[str, Value]]:
    """`count` settings: {} (the defaults) first, then draws; each names only what it changes."""
    out: list[dict[str, Value]] = [{}]
    for k in range(1, count):
        rng = random.Random(key("sample", seed, text, k))
        draw = {p.name: v for p in params if (v := _draw(p, rng)) != p.default}
        out.append(draw)
    return out


def _draw(p: ParamSpec, rng: random.Random) -> Value:
    d = p.default
    if isinstance(d, bool):
        return (not d) if rng.random() < FLIP else d
    if isinstance(d, int):
        if p.min is None or p.max is None or math.ceil(p.min) > math.floor(p.max):
            return d
        return rng.randint(math.ceil(p.min), math.floor(p.max))
    if isinstance(d, float):
        lo, hi = (p.min, p.max) if p.min is not None and p.max is not None else (d * 0.8, d * 1.25)
        lo, hi = float(min(lo, hi)), float(max(lo, hi))
        if hi <= lo:
            return d
        digits = max(0, -math.floor(math.log10((hi - lo) / 100)))
        value = round(lo + rng.random() * (hi - lo), digits)
        return float(min(max(value, lo), hi))
    return d  # vectors keep their default
