"""Runs inside Blender's Python (bpy 5.0 or 4.2): what the Random Value node computes, read back.

    python blender_random_values.py IN.npz OUT.npz

Two kinds of case, each evaluated through a Geometry Nodes modifier and stored with Store Named
Attribute, then read from the evaluated mesh:
- "attr_<type>": a mesh of M loose points whose attributes hold every input per point (id, seed, min,
  max, probability), read with Named Attribute nodes: any int32 id or seed, fields on every input.
- "line_<type>_<k>": a Mesh Line of `line_count` points, ID left to its implicit field (the index),
  seed, min, max and probability set on the node's sockets (line_settings[k]): the path a user makes.
- "implicit_id": loose points with an `id` attribute (the ids of "attr_FLOAT"), the Float type's
  ID socket unlinked: the implicit field reads `id` where it exists, the index only where not.
Only bpy and numpy are imported (tests/test_blender_hash.py compares the results).
"""

from __future__ import annotations

import sys
from typing import Any

import bpy
import numpy as np

TYPES = {  # Random Value data_type: (attribute type, its foreach field, numpy dtype, width)
    "FLOAT": ("FLOAT", "value", np.float32, 1),
    "INT": ("INT", "value", np.int32, 1),
    "FLOAT_VECTOR": ("FLOAT_VECTOR", "vector", np.float32, 3),
    "BOOLEAN": ("BOOLEAN", "value", np.bool_, 1),
}
SOCKETS = {  # the inputs each data type uses, by identifier (names repeat: three "Min")
    "FLOAT": ("Min_001", "Max_001"),
    "INT": ("Min_002", "Max_002"),
    "FLOAT_VECTOR": ("Min", "Max"),
    "BOOLEAN": ("Probability",),
}


def by_id(sockets: Any, identifier: str) -> Any:
    return next(s for s in sockets if s.identifier == identifier)


def value_output(node: Any) -> Any:
    return next(s for s in node.outputs if s.enabled)


def group_with(dtype: str, feed: Any) -> Any:
    """Group: geometry in → store Random Value (inputs set up by `feed(group, node)`) as "out"."""
    group = bpy.data.node_groups.new(f"random_{dtype}", "GeometryNodeTree")
    group.interface.new_socket(name="Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    group.interface.new_socket(name="Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    gin = group.nodes.new("NodeGroupInput")
    gout = group.nodes.new("NodeGroupOutput")
    rv = group.nodes.new("FunctionNodeRandomValue")
    rv.data_type = dtype
    store = group.nodes.new("GeometryNodeStoreNamedAttribute")
    store.data_type = TYPES[dtype][0]
    store.domain = "POINT"
    by_id(store.inputs, "Name").default_value = "out"
    geometry = feed(group, rv, gin.outputs[0])
    group.links.new(geometry, store.inputs["Geometry"])
    group.links.new(value_output(rv), next(s for s in store.inputs if s.name == "Value" and s.enabled))
    group.links.new(store.outputs[0], gout.inputs[0])
    return group


def read_out(group: Any, mesh: Any, dtype: str) -> Any:
    obj = bpy.data.objects.new(group.name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    obj.modifiers.new("GN", "NODES").node_group = group
    ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    m = ev.to_mesh()
    _, field, npt, width = TYPES[dtype]
    out = np.zeros(len(m.vertices) * width, dtype=npt)
    m.attributes["out"].data.foreach_get(field, out)
    ev.to_mesh_clear()
    return out.reshape(-1, 3) if width == 3 else out


def points_with(name: str, attrs: dict[str, Any]) -> Any:
    """A mesh of loose vertices carrying the given point attributes."""
    count = len(next(iter(attrs.values())))
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(count)
    for key, values in attrs.items():
        kind = {"i": "INT", "f": "FLOAT"}[values.dtype.kind] if values.ndim == 1 else "FLOAT_VECTOR"
        attr = mesh.attributes.new(key, kind, "POINT")
        attr.data.foreach_set("vector" if kind == "FLOAT_VECTOR" else "value", values.ravel())
    return mesh


def attr_case(dtype: str, inputs: dict[str, Any]) -> Any:
    """Every input of the node from a per-point attribute of the same name as its identifier."""
    kinds = {"INT": "INT", "FLOAT": "FLOAT", "FLOAT_VECTOR": "FLOAT_VECTOR"}

    def feed(group: Any, rv: Any, geometry: Any) -> Any:
        for ident, values in inputs.items():
            named = group.nodes.new("GeometryNodeInputNamedAttribute")
            named.data_type = kinds[
                "FLOAT_VECTOR" if values.ndim == 2 else {"i": "INT", "f": "FLOAT"}[values.dtype.kind]
            ]
            named.inputs["Name"].default_value = ident
            attribute = next(s for s in named.outputs if s.enabled and s.name == "Attribute")
            group.links.new(attribute, by_id(rv.inputs, ident))
        return geometry

    return read_out(group_with(dtype, feed), points_with(f"attr_{dtype}", inputs), dtype)


def line_case(dtype: str, count: int, setting: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    """Mesh Line points, ID implicit (index), the rest on the node's sockets; also what the sockets
    hold after setting (they clamp to their declared range)."""
    held: dict[str, Any] = {}

    def feed(group: Any, rv: Any, geometry: Any) -> Any:
        line = group.nodes.new("GeometryNodeMeshLine")
        by_id(line.inputs, "Count").default_value = count
        for ident, value in setting.items():
            sock = by_id(rv.inputs, ident)
            sock.default_value = value
            held[ident] = list(sock.default_value) if ident in ("Min", "Max") else [sock.default_value]
        return line.outputs[0]

    return read_out(group_with(dtype, feed), bpy.data.meshes.new(f"line_{dtype}"), dtype), held


def implicit_id_case(ids: Any) -> Any:
    return read_out(group_with("FLOAT", lambda group, rv, geometry: geometry), points_with("ids", {"id": ids}), "FLOAT")


def main(argv: list[str]) -> int:
    data = np.load(argv[0], allow_pickle=True)  # the line settings are dicts
    out: dict[str, Any] = {"version": np.array(bpy.app.version)}
    for dtype in TYPES:
        inputs = {k.split("/", 1)[1]: data[k] for k in data.files if k.startswith(f"attr_{dtype}/")}
        out[f"attr_{dtype}"] = attr_case(dtype, inputs)
        for k, setting in enumerate(data[f"line_{dtype}"].tolist()):
            values, held = line_case(dtype, int(data["line_count"]), setting)
            out[f"line_{dtype}_{k}"] = values
            out[f"held_{dtype}_{k}"] = np.array([v for i in sorted(held) for v in held[i]], dtype=np.float64)
    out["implicit_id"] = implicit_id_case(data["attr_FLOAT/ID"])
    np.savez(argv[1], **out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
