"""proc3d: a compiler toolkit for procedural 3D shapes written in PCG.

    import proc3d
    program = proc3d.check(open("table.pcg").read(), filename="table.pcg")
    [p.name for p in program.params]
    proc3d.compile(text, "ir", params={"leg_height": 2.0})

    model = proc3d.load("table.pcg")   # live edits (docs/evaluator.md)
    model.params                       # `pcgc params --json` entries, each with its current "value"
    model.values                       # {"leg_height": 0.72, ...}
    model.set(leg_height=1.0)          # checked; a bad value raises PCGError and changes nothing
    model.mesh()                       # the Mesh at the current values, recomputed incrementally
    model.undo(); model.redo()         # True when there was a step to take

Errors are raised as `proc3d.PCGError`, which carries structured `Diagnostic`s. Text given to
the API reads as a file does (a byte-order mark is dropped).
Attributes are imported lazily so that `pcgc --help` stays fast.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

if TYPE_CHECKING:
    from collections.abc import Mapping

    from proc3d.diagnostics import Diagnostic, PCGError
    from proc3d.geometry.model import Model
    from proc3d.ir.core import Program
    from proc3d.lang.ast import Module

_LAZY = {
    "PCGError": ("proc3d.diagnostics", "PCGError"),
    "Diagnostic": ("proc3d.diagnostics", "Diagnostic"),
    "Program": ("proc3d.ir.core", "Program"),
}


def parse(source: str, filename: str = "<input>") -> Module:
    """Parse PCG text into its syntax tree (raises PCGError on syntax errors)."""
    from proc3d.driver import parse as _parse

    return _parse(source, filename)


def check(source: str, filename: str = "<input>") -> Program:
    """Parse, lower and verify; returns the typed, folded IR program. Warnings are on `.warnings`."""
    from proc3d.diagnostics import Source
    from proc3d.driver import check_source

    return check_source(Source(source, filename))


def compile(
    source: str,
    target: str,
    params: Mapping[str, object] | None = None,
    filename: str = "<input>",
    unsupported: str = "error",
) -> str | bytes:
    """Compile PCG text to a target's output. `params` override parameter values (checked).
    `unsupported` says what a node the target cannot express does: "error" (PCG340, the default),
    "warn" (baked into a mesh where its inputs are constant, with a PCG340 warning; still an
    error where it depends on a parameter) or "ignore" (the same, without the warning)."""
    from proc3d.driver import compile as _compile

    return _compile(source, target, params, filename, unsupported)


def load(path: str, vertex_limit: int | None = None, face_limit: int | None = None) -> Model:
    """Load a .pcg file for live editing (docs/evaluator.md): `.params` (the `pcgc params --json`
    entries with each current "value"), `.values` (name -> current value), `.set(**values)`
    (checked as --set; a bad value raises PCGError and changes nothing), `.mesh()`, `.curves()`
    (the curves mesh() leaves out: each spline's points, closed or not, and its part), `.warnings`
    (what the last mesh() settled as Blender does, PCG110), and `.undo()` / `.redo()` (True when
    there was a step to take).

    The vertices and faces held by all the program's node outputs are counted against a budget
    (250,000 each unless given) before anything is allocated; past it, PCG400."""
    from proc3d.driver import check_source, read_source
    from proc3d.geometry.model import Model

    return Model(check_source(read_source(path)), vertex_limit, face_limit)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        return getattr(importlib.import_module(module), attr)
    raise AttributeError(f"module 'proc3d' has no attribute {name!r}")


__all__ = ["Diagnostic", "PCGError", "Program", "__version__", "check", "compile", "load", "parse"]
