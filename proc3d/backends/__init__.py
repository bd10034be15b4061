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
    sliders: bool = False  # parameters become UI sliders: a number without a range warns (PCG320)


# name -> (module, attribute holding its Target)
_MODULES: dict[str, tuple[str, str]] = {
    "blender": ("proc3d.backends.blender", "TARGET"),
    "glb": ("proc3d.backends.gltf", "GLB"),
    "gltf": ("proc3d.backends.gltf", "GLTF"),
    "infinigen": ("proc3d.backends.infinigen", "TARGET"),
    "ir": ("proc3d.backends.ir", "TARGET"),
    "obj": ("proc3d.backends.meshfile", "OBJ"),
    "openscad": ("proc3d.backends.openscad", "TARGET"),
    "ply": ("proc3d.backends.meshfile", "PLY"),
    "stl": ("proc3d.backends.meshfile", "STL"),
    "usd": ("proc3d.backends.usd", "TARGET"),
}


def available() -> list[str]:
    return sorted(_MODULES)


def get(name: str) -> Target | None:
    entry = _MODULES.get(name)
    if entry is None:
        return None
    module, attr = entry
    target: Target = getattr(importlib.import_module(module), attr)
    return target
