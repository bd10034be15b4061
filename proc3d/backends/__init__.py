"""Compile targets. Each target is one module, loaded only when it is asked for (import time matters:
`pcgc --help` must not pull in bpy, pxr or trimesh)."""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Protocol

from proc3d.ir.core import Program


class Emitter(Protocol):
    def __call__(self, program: Program) -> str | bytes: ...


@dataclass(frozen=True)
class Target:
    name: str
    description: str
    extension: str
    baked: bool  # needs every parameter bound to a constant (mesh formats)
    native: frozenset[str]  # table nodes with a lowering that this target expresses itself
    emit: Emitter


# name -> module defining `TARGET: Target`
_MODULES: dict[str, str] = {
    "ir": "proc3d.backends.ir",
}


def available() -> list[str]:
    return sorted(_MODULES)


def get(name: str) -> Target | None:
    module = _MODULES.get(name)
    if module is None:
        return None
    target: Target = importlib.import_module(module).TARGET
    return target
