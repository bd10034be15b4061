"""Compile targets. Each target is one module, loaded only when it is asked for (import time matters:
`pcgc --help` must not pull in bpy, pxr or trimesh)."""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol

from proc3d.ir.core import Program


class Emitter(Protocol):
    def __call__(self, program: Program) -> str | bytes: ...


class Writer(Protocol):
    """Writes a target's output to `path` in another form that the path's extension asks for
    (`.usdc`, `.usdz`), whole or not at all."""

    def __call__(self, program: Program, output: str | bytes, path: str, /) -> None: ...


@dataclass(frozen=True)
class Target:
    name: str
    description: str
    extension: str
    baked: bool  # needs every parameter bound to a constant (mesh formats)
    native: frozenset[str]  # table nodes with a lowering that this target expresses itself
    emit: Emitter
    sliders: bool = False  # parameters become UI sliders: a number without a range warns (PCG320)
    # Output extensions this target writes in another form, by the path (`-o x.usdz`) ...
    writers: Mapping[str, Writer] = field(default_factory=dict)
    # ... or that another target writes (`--target gltf -o x.glb` is the glb target).
    retarget: Mapping[str, str] = field(default_factory=dict)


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


def for_output(name: str, path: str | None) -> str:
    """The target that writes `path`: `name`, or the one its extension names (gltf's `.glb`)."""
    tgt = get(name)
    if tgt is None or not path:
        return name
    ext = _extension(path)
    return tgt.retarget.get(ext, name)


def writer_for(target: Target, path: str | None) -> Writer | None:
    """The writer of another form that `path`'s extension asks `target` for, if any."""
    return target.writers.get(_extension(path)) if path else None


def output_forms() -> list[tuple[str, str, str, str]]:
    """Every file the targets write, as (form, target, extension, description): each target's own
    and the other forms its writers make (`usdz`: the usd target written as a .usdz)."""
    forms = []
    for name in available():
        tgt = get(name)
        assert tgt is not None
        forms.append((name, name, tgt.extension, tgt.description))
        for ext in tgt.writers:
            forms.append((ext.lstrip("."), name, ext, f"{tgt.description}, written as {ext}"))
    return forms


def _extension(path: str) -> str:
    dot = path.rfind(".")
    return path[dot:].lower() if dot > path.rfind("/") else ""


def get(name: str) -> Target | None:
    entry = _MODULES.get(name)
    if entry is None:
        return None
    module, attr = entry
    target: Target = getattr(importlib.import_module(module), attr)
    return target
