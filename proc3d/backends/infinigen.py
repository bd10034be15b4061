"""Target `infinigen`: Infinigen NodeWrangler code, in the style of Infinigen's own node transpiler.

A `geometry_nodes(nw)` function exposes every parameter and makes one `nw.new_node(...)` per node;
`apply(obj, **params)` adds it with `surface.add_geomod`. Infinigen 1.15.5 (on Blender 4.2) has two
known problems, worked around here: its `Nodes` enum lacks some nodes (those are created by
bl_idname), and exposing a bool with a default raises, so defaults, ranges and descriptions are
set on the group interface afterwards. The graph is `blender_graph`'s, the same as the blender
target's.
"""

from __future__ import annotations

from typing import Any

from proc3d.backends import Target
from proc3d.backends.blender_graph import blender_graph, supports
from proc3d.backends.templating import Code, generated_by, ident, py, render, unique_names
from proc3d.ir.core import Program

# bl_idname -> the attribute of infinigen 1.15.5's `Nodes` that holds it (checked against the real
# package by tests/test_blender_targets.py). Nodes missing from the enum are created by bl_idname.
NODES_ENUM = {
    "FunctionNodeBooleanMath": "BooleanMath",
    "FunctionNodeCompare": "Compare",
    "FunctionNodeFloatToInt": "FloatToInt",
    "GeometryNodeCurvePrimitiveCircle": "CurveCircle",
    "GeometryNodeCurvePrimitiveLine": "CurveLine",
    "GeometryNodeCurveToMesh": "CurveToMesh",
    "GeometryNodeExtrudeMesh": "ExtrudeMesh",
    "GeometryNodeFillCurve": "FillCurve",
    "GeometryNodeFilletCurve": "FilletCurve",
    "GeometryNodeFlipFaces": "FlipFaces",
    "GeometryNodeInstanceOnPoints": "InstanceOnPoints",
    "GeometryNodeJoinGeometry": "JoinGeometry",
    "GeometryNodeMeshBoolean": "MeshBoolean",
    "GeometryNodeMeshCircle": "MeshCircle",
    "GeometryNodeMeshCube": "MeshCube",
    "GeometryNodeMeshGrid": "MeshGrid",
    "GeometryNodeMeshIcoSphere": "MeshIcoSphere",
    "GeometryNodeMeshLine": "MeshLine",
    "GeometryNodeMeshUVSphere": "MeshUVSphere",
    "GeometryNodeRealizeInstances": "RealizeInstances",
    "GeometryNodeSwitch": "Switch",
    "GeometryNodeTransform": "Transform",
    "ShaderNodeClamp": "Clamp",
    "ShaderNodeCombineXYZ": "CombineXYZ",
    "ShaderNodeMapRange": "MapRange",
    "ShaderNodeMath": "Math",
    "ShaderNodeMix": "Mix",
    "ShaderNodeSeparateXYZ": "SeparateXYZ",
    "ShaderNodeVectorMath": "VectorMath",
}
# NodeWrangler finds inputs by their (enabled) name; the Mix node's identifiers are not names.
_SOCKET_NAMES = {
    "A_Float": "A",
    "B_Float": "B",
    "Factor_Float": "Factor",
    "A_Vector": "A",
    "B_Vector": "B",
    "Min_001": "Min",  # Random Value, Float (its data_type enables these under the names)
    "Max_001": "Max",
}


# The group add_geomod makes already has a geometry input called "Geometry", and NodeWrangler
# finds group inputs by name: a parameter of that name would get the geometry socket.
_GROUP_SOCKETS = ("Geometry",)


def _source(entry: dict[str, Any]) -> Code:
    return Code(f"_out({ident(entry['link'])}, {py(entry['output'])})")


def _node(n: dict[str, Any], sockets: dict[str, str]) -> dict[str, Any]:
    inputs: list[dict[str, Any]] = []
    multi: dict[Any, list[Code]] = {}
    for i in n["inputs"]:
        if i.get("fixed") or i.get("if_present"):
            # Hidden inputs at Blender's defaults: Infinigen's style leaves them out. A socket only
            # newer Blenders have is not in Infinigen's 4.2 (where Curve to Mesh reads the radius).
            continue
        key = _SOCKET_NAMES.get(i["socket"], i["socket"]) if isinstance(i["socket"], str) else i["socket"]
        if "value" in i:
            inputs.append({"key": key, "value": py(i["value"])})
        elif "param" in i:
            inputs.append({"key": key, "value": Code(f"group_input.outputs[{py(sockets[i['param']])}]")})
        elif i.get("multi"):
            if key not in multi:
                multi[key] = []
                inputs.append({"key": key, "multi": True})
            multi[key].append(_source(i))
        else:
            inputs.append({"key": key, "value": _source(i)})
    for entry in inputs:
        if entry.pop("multi", False):
            # Blender puts each new link to a multi-input socket first: list them last to first.
            entry["value"] = Code("[" + ", ".join(reversed(multi[entry["key"]])) + "]")
    attrs = [(p["prop"], p["value"]) for p in n["props"]]
    enum = NODES_ENUM.get(n["idname"])
    node_type = Code(f"Nodes.{ident(enum)}") if enum else py(n["idname"])
    return {"id": n["id"], "node_type": node_type, "label": n["label"], "inputs": inputs, "attrs": attrs}


def emit(program: Program) -> str:
    graph = blender_graph(program)
    names = [p["name"] for p in graph["params"]]
    sockets = dict(zip(names, unique_names(names, _GROUP_SOCKETS), strict=True))
    params = [{**p, "socket": sockets[p["name"]]} for p in graph["params"]]
    out = graph["output"]
    if "link" in out:
        output = _source(out)
    elif "param" in out:
        output = Code(f"group_input.outputs[{py(sockets[out['param']])}]")
    else:
        output = Code("None")
    first = graph["params"][0] if graph["params"] else None
    example = f"{first['name']}={py(first['default'])}" if first else ""
    return render(
        "infinigen/module.py.j2",
        generated_by=generated_by(program),
        module_name=program.name,
        example_kwarg=example,
        name=graph["name"],
        params=params,
        nodes=[_node(n, sockets) for n in graph["nodes"] if not n.get("optional")],  # see _node
        output=output,
    )


TARGET = Target(
    name="infinigen",
    description="Infinigen NodeWrangler code (geometry_nodes(nw), apply(obj, **params))",
    extension=".py",
    baked=False,
    native=frozenset(),
    emit=emit,
    sliders=True,
    supports=supports,
)
