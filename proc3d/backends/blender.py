"""Target `blender`: a Python script that builds the program as a Geometry Nodes group.

The script (templates/blender/script.py.j2) is self-contained: it carries proc3d/blender_support.py
for the version-dependent details, then one line per node, property, value and link, read off
`blender_graph`. Parameters become the group's inputs, so they show on the modifier as sliders
(floats, ints), checkboxes (bools) and vector fields, with their defaults, ranges and descriptions.
"""

from __future__ import annotations

import pathlib
from typing import Any

from proc3d.backends import Target
from proc3d.backends.blender_graph import blender_graph, supports
from proc3d.backends.templating import Code, generated_by, render
from proc3d.ir.core import Program

SUPPORT = pathlib.Path(__file__).resolve().parent.parent / "blender_support.py"


def _inputs(node: dict[str, Any]) -> list[dict[str, Any]]:
    """Input entries in emission order; links into one multi-input socket grouped (kept in order)."""
    out: list[dict[str, Any]] = []
    multi: dict[Any, dict[str, Any]] = {}
    for i in node["inputs"]:
        if "value" in i:
            out.append({"kind": "value", **i})
        elif "param" in i:
            out.append({"kind": "param", **i})
        elif i.get("multi"):
            entry = multi.get(i["socket"])
            if entry is None:
                entry = multi[i["socket"]] = {"kind": "links", "socket": i["socket"], "sources": []}
                out.append(entry)
            entry["sources"].append((i["link"], i["output"]))
        else:
            out.append({"kind": "link", **i})
    return out


def emit(program: Program) -> str:
    graph = blender_graph(program)
    nodes = [{**n, "inputs": _inputs(n)} for n in graph["nodes"]]
    return render(
        "blender/script.py.j2",
        generated_by=generated_by(program),
        script_name=f"{program.name}.py",
        support=Code(SUPPORT.read_text(encoding="utf-8")),  # proc3d's own code
        name=graph["name"],
        params=graph["params"],
        nodes=nodes,
        output=graph["output"],
        input_location=graph["input_location"],
        output_location=graph["output_location"],
    )


def write_blend(program: Program, output: str | bytes, path: str, /) -> None:
    """`-o x.blend`: the script run in Blender (the bpy wheel's environment), saved as a .blend
    holding the object with its Geometry Nodes modifier; whole or not at all (PCG310 says why)."""
    from proc3d.render import save_blend  # runs Blender in a subprocess: only when asked

    save_blend(program, str(output), path)


TARGET = Target(
    name="blender",
    description="Blender Python building a Geometry Nodes group; parameters are modifier inputs",
    extension=".py",
    baked=False,
    native=frozenset(),
    emit=emit,
    sliders=True,
    supports=supports,
    writers={".blend": write_blend},  # the extension asks for the script run and saved by Blender
)
