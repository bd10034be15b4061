"""Helpers that build a Geometry Nodes group inside Blender (4.2 LTS and 5.0). bpy only.

One copy serves two users: `proc3d/blender_runner.py` imports it (the conformance oracle), and the
`blender` target pastes its source into every generated script, so a script is self-contained and
runs with `blender --background --python script.py` or in any bpy session. Nothing here may
import from proc3d: Blender's Python does not have it.

Version differences handled here: Blender 5.0 turned some node properties into menu sockets that
take display names (Fill Curve, Fillet Curve); new links to a multi-input socket (Join Geometry)
go first, so they are made last to first.
"""

from typing import Any

import bpy

MIN_VERSION = (4, 2, 0)


def require_version(minimum: tuple[int, int, int] = MIN_VERSION) -> None:
    if tuple(bpy.app.version) < tuple(minimum):
        found = ".".join(str(v) for v in bpy.app.version)
        need = ".".join(str(v) for v in minimum)
        raise SystemExit(f"pcgc: this script needs Blender {need} or newer; this is Blender {found}")


def new_group(name: str) -> Any:
    """The node group called `name`, emptied if it exists: running a script twice is safe."""
    group = bpy.data.node_groups.get(name)
    if group is None or group.bl_idname != "GeometryNodeTree":
        group = bpy.data.node_groups.new(name, "GeometryNodeTree")
    group.nodes.clear()
    group.interface.clear()
    return group


def add_input(
    group: Any,
    name: str,
    socket_type: str,
    default: Any,
    minimum: float | None = None,
    maximum: float | None = None,
    description: str = "",
) -> Any:
    sock = group.interface.new_socket(name=name, in_out="INPUT", socket_type=socket_type)
    sock.default_value = default
    if minimum is not None:
        sock.min_value = minimum
    if maximum is not None:
        sock.max_value = maximum
    sock.description = description
    return sock


def add_output(group: Any) -> Any:
    return group.interface.new_socket(name="Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")


def new_node(group: Any, idname: str, label: str, location: tuple[float, float]) -> Any:
    try:
        node = group.nodes.new(idname)
    except RuntimeError:
        found = ".".join(str(v) for v in bpy.app.version)
        raise SystemExit(f"pcgc: Blender {found} has no node {idname} (needed for '{label or idname}')") from None
    node.label = label
    node.location = location
    return node


def set_prop(node: Any, prop: str, value: Any, menu: str | None = None, label: str | None = None) -> None:
    """A node property; in Blender 5.0 some are menu sockets set by their display name."""
    sock = next((s for s in node.inputs if menu and s.name == menu and s.bl_idname == "NodeSocketMenu"), None)
    if sock is not None:
        sock.default_value = label
    else:
        setattr(node, prop, value)


def input_socket(node: Any, key: str | int) -> Any:
    if isinstance(key, int):
        return node.inputs[key]
    for sock in node.inputs:  # identifiers first: the Mix node has three inputs named "A"
        if sock.identifier == key and sock.enabled:
            return sock
    for sock in node.inputs:
        if sock.name == key and sock.enabled:
            return sock
    for sock in node.inputs:  # a hidden socket (Fill Segments without a fill): setting it is harmless
        if sock.identifier == key or sock.name == key:
            return sock
    found = ".".join(str(v) for v in bpy.app.version)
    raise SystemExit(f"pcgc: in Blender {found}, node {node.bl_idname} ('{node.label}') has no input {key!r}")


def output_socket(node: Any, key: str | int) -> Any:
    if isinstance(key, int):
        return node.outputs[key]
    for sock in node.outputs:
        if (sock.identifier == key or sock.name == key) and sock.enabled:
            return sock
    found = ".".join(str(v) for v in bpy.app.version)
    raise SystemExit(f"pcgc: in Blender {found}, node {node.bl_idname} ('{node.label}') has no output {key!r}")


def set_input(node: Any, key: str | int, value: Any) -> None:
    input_socket(node, key).default_value = value


def link(group: Any, source: Any, source_key: str | int, node: Any, key: str | int) -> None:
    group.links.new(output_socket(source, source_key), input_socket(node, key))


def link_if_present(group: Any, source: Any, source_key: str | int, node: Any, key: str) -> None:
    """A link into a socket one Blender version has and another has not (Curve to Mesh's Scale,
    new in 5.0): made where the socket is."""
    if any(sock.identifier == key or sock.name == key for sock in node.inputs):
        link(group, source, source_key, node, key)


def link_all(group: Any, sources: list[tuple[Any, str | int]], node: Any, key: str | int) -> None:
    """Several links into one multi-input socket, kept in the given order."""
    for source, source_key in reversed(sources):  # each new link goes first
        link(group, source, source_key, node, key)


def add_object(group: Any, name: str) -> Any:
    """An object carrying the group as a Geometry Nodes modifier, linked to the scene."""
    mesh = bpy.data.meshes.new(name)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    mod = obj.modifiers.new("PCG", "NODES")
    mod.node_group = group
    return obj


def reset_inputs(mod: Any) -> None:
    """Set the modifier's inputs to the group's defaults (after the group was rebuilt in place)."""
    for item in mod.node_group.interface.items_tree:
        if item.item_type == "SOCKET" and item.in_out == "INPUT" and hasattr(item, "default_value"):
            value = item.default_value
            mod[item.identifier] = tuple(value) if hasattr(value, "__len__") else value
    mod.id_data.update_tag()
