"""OpenSCAD identifiers: the words OpenSCAD reserves, and a namer that keeps PCG names off them."""

from __future__ import annotations

import re

KEYWORDS = frozenset(
    [
        "module",
        "function",
        "if",
        "else",
        "for",
        "let",
        "each",
        "assert",
        "echo",
        "include",
        "use",
        "true",
        "false",
        "undef",
        "intersection_for",
    ]
)
CONSTANTS = frozenset({"PI"})
BUILTIN_MODULES = frozenset(
    [
        "cube",
        "sphere",
        "cylinder",
        "polyhedron",
        "square",
        "circle",
        "polygon",
        "text",
        "import",
        "surface",
        "translate",
        "rotate",
        "scale",
        "resize",
        "mirror",
        "multmatrix",
        "color",
        "offset",
        "hull",
        "minkowski",
        "union",
        "difference",
        "intersection",
        "render",
        "children",
        "linear_extrude",
        "rotate_extrude",
        "projection",
        "group",
        "parent_module",
    ]
)


class Namer:
    """Unique OpenSCAD identifiers for one namespace. A PCG name is already an identifier; one that
    OpenSCAD reserves, or that would shadow a builtin or a helper, gets a trailing underscore."""

    def __init__(self, reserved: frozenset[str]) -> None:
        self.reserved = reserved
        self.used: set[str] = set()

    def __call__(self, wanted: str) -> str:
        name = re.sub(r"[^A-Za-z0-9_]", "_", wanted) or "_"
        if name[0].isdigit():
            name = "_" + name
        # No helper name ends in "_", so one appended keeps a name off the helpers' too.
        while name in self.reserved or name in self.used or (name.startswith("pcg_") and not name.endswith("_")):
            name += "_"
        self.used.add(name)
        return name
