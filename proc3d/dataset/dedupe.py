"""Duplicate measures of the validate stage, applied by the driver over all items in id order (the
first of a group is kept).

- exact: the same program after `pcgc fmt` (spacing and layout do not count);
- near: the same program up to its numbers (the canonical text with every number taken out), and
  surface samples closer than `near` of the larger bounding-box diagonal: the symmetric mean
  distance from each of 256 points to the other shape's nearest (Chamfer), both centred. The
  samples are drawn with one seed, so two settings of one program that move a part by a hair
  differ by about that hair, not by the sampling noise.
Near duplicates are only looked for among programs of one structure: programs of different code
that happen to look alike are kept.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

NEAR = 0.005  # of the diagonal: half a centimetre on a chair a metre across


def chamfer(a: Any, b: Any) -> float:
    d = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=2))
    return float((d.min(axis=1).mean() + d.min(axis=0).mean()) / 2)


def duplicates(items: Iterable[tuple[str, dict[str, Any]]], near: float = NEAR) -> dict[str, tuple[str, str]]:
    """item id -> (the kept item it duplicates, "exact" or "near"), for (id, validate result) in
    id order."""
    exact: dict[str, str] = {}
    groups: dict[str, list[tuple[str, Any, float]]] = {}
    out: dict[str, tuple[str, str]] = {}
    for item, v in items:
        if v["exact"] in exact:
            out[item] = (exact[v["exact"]], "exact")
            continue
        exact[v["exact"]] = item
        pts = np.asarray(v["points"], dtype=np.float64)
        pts = pts - (pts.min(axis=0) + pts.max(axis=0)) / 2
        diag = float(np.linalg.norm(v["size"])) or 1.0
        group = groups.setdefault(v["structure"], [])
        twin = next((k for k, p, dg in group if chamfer(pts, p) < near * max(diag, dg)), None)
        if twin is not None:
            out[item] = (twin, "near")
            continue
        group.append((item, pts, diag))
    return out
