"""Compile targets. Each target is one module, loaded only when it is asked for (import time matters:
`pcgc --help` must not pull in bpy, pxr or trimesh).

The contract (docs/contributing.md, "Adding a target"): a `Target` names its output, says which
nodes it expresses itself (`native`), which it cannot express at all (`supports`, checked before
emitting by `proc3d.backends.support`, one PCG340 per refused node) and which other files its
writers make (`writers`, by extension). Built-in targets are listed in `_MODULES`; a third-party
package adds one through the `proc3d.targets` entry-point group (name = "module:ATTRIBUTE").
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

from proc3d.ir.core import Op, Program

if TYPE_CHECKING:
    from importlib.metadata import EntryPoint

ENTRY_POINTS = "proc3d.targets"  # the entry-point group third-party targets register in


class Emitter(Protocol):
    def __call__(self, program: Program) -> str | bytes: ...


class Writer(Protocol):
    """Writes a target's output to `path` in another form that the path's extension asks for
    (`.usdc`, `.usdz`), whole or not at all."""

    def __call__(self, program: Program, output: str | bytes, path: str, /) -> None: ...


@dataclass(frozen=True)
class Reason:
    """Why a target cannot express a node: `why` completes "target T cannot express 'node': …";
    `hint` says what to write instead; `bakeable`, whether the node's mesh baked would do."""

    why: str
    hint: str = ""
    bakeable: bool = True  # False: its baked mesh would not express it either (a surface is no solid)


def supports_everything(op: Op) -> Reason | None:
    return None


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
    # Whether the target expresses a node of the legalized program: None, or why not. It sees the
    # op with its operands (an op carries them), never the program: what it answers is the node's.
    supports: Callable[[Op], Reason | None] = supports_everything
    # What depends on how the program uses a node, not on the node alone (OpenSCAD: a grid is faces
    # to extrude, but no solid): the refused ops of a whole program, with their reasons.
    supports_in: Callable[[Program], Mapping[Op, Reason]] | None = None
    # The emitter writes a `baked` op (proc3d.backends.support.baked_mesh: a constant mesh), so a
    # refused node whose inputs are all constant can be baked (`unsupported="warn"`).
    holds_baked: bool = False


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
    return sorted(_MODULES.keys() | _plugins().keys())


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
        plugin = _plugins().get(name)
        return None if plugin is None else _load_plugin(name, plugin)
    module, attr = entry
    target: Target = getattr(importlib.import_module(module), attr)
    return target


def _plugins() -> dict[str, EntryPoint]:
    """Targets other packages register (`[project.entry-points."proc3d.targets"]`); a built-in's
    name stays the built-in's. Read on each call: cheap, and a test can install a distribution."""
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group=ENTRY_POINTS) if ep.name not in _MODULES}


def _load_plugin(name: str, plugin: EntryPoint) -> Target:
    # Another package's code: whatever goes wrong loading it is a diagnostic, not a traceback.
    from proc3d.diagnostics import Diagnostic, PCGError

    try:
        target = plugin.load()
        why = "" if isinstance(target, Target) and target.name == name else f"is not a Target named '{name}'"
    except Exception as err:  # an import error, or anything its module raises
        why = f"does not load: {type(err).__name__}: {err}"
    if why:
        hint = f'the package registering it in [project.entry-points."{ENTRY_POINTS}"] must fix {plugin.value}'
        raise PCGError([Diagnostic("PCG300", f"target '{name}' ({plugin.value}) {why}", None, hint)])
    assert isinstance(target, Target)
    return target
