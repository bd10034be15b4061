"""A program as a Blender Geometry Nodes graph: plain data, read off the node table.

`blender_graph(program)` turns a legalized program into a JSON-ready description: the group's
inputs (one per parameter) and one entry per node with its bl_idname, properties, input values and
links. `proc3d/blender_runner.py` builds it inside Blender (the conformance oracle); the Blender
target's script template renders the same description.
"""

from __future__ import annotations

from typing import Any

from proc3d.backends import Reason
from proc3d.backends.generator import Generator
from proc3d.backends.support import Expresses, check
from proc3d.ir.core import BUILTINS, Op, Program, Value
from proc3d.ir.passes import PipelineOptions, run_pipeline
from proc3d.ir.schema import Blender, NodeDef
from proc3d.ir.table import NODES
from proc3d.ir.types import BOOL, FLOAT, INT, VECTOR, GeometryType, ScalarType, single

# Layout in node-editor units: columns wide enough for a node, heights estimated from socket counts
# (Blender draws about 22 units per socket row) with room to spare, so nodes never overlap.
_COLUMN_WIDTH = 260.0
_NODE_WIDTH = 200.0
_NODE_BASE_HEIGHT = 60.0
_SOCKET_HEIGHT = 24.0
_NODE_GAP = 40.0

_SOCKET_TYPES = {
    "float": "NodeSocketFloat",
    "int": "NodeSocketInt",
    "bool": "NodeSocketBool",
    "vector": "NodeSocketVector",
}


def _switch_type(op: Op) -> str:
    if isinstance(op.type, GeometryType):
        return "GEOMETRY"
    t = single(op.type)
    assert isinstance(t, ScalarType)
    return {FLOAT: "FLOAT", INT: "INT", BOOL: "BOOLEAN", VECTOR: "VECTOR"}[t]


def _json_value(v: Value) -> Any:
    return list(v) if isinstance(v, tuple) else v


def output_socket(op: Op) -> str | int:
    nd = NODES[op.name]
    assert nd.blender is not None, op.name
    if nd.blender.output_from:
        opt = nd.option(nd.blender.output_from)
        assert opt is not None
        return str(opt.blender_value(op.attr(opt.name)))
    return nd.blender.output


def supports(op: Op) -> Reason | None:
    """What the blender and infinigen targets express: every node with its own Blender node (the
    legalized program has nothing else: a node without one is lowered to nodes with one)."""
    if op.name in BUILTINS or NODES[op.name].blender is not None:
        return None
    return Reason("it has no Blender node, and no lowering to nodes that have one")


BLENDER_NODES = Expresses("blender", supports)


class GraphBuilder(Generator[None]):
    """One node entry per op, read off the table; `node_<name>` where a node says more than that."""

    def __init__(self, program: Program) -> None:
        super().__init__(program)
        self.ids: dict[Op, str] = {}
        self.nodes: list[dict[str, Any]] = []
        self.depth: dict[Op, int] = {}
        self.column_height: dict[int, float] = {}
        self.outputs: dict[Op, str] = {}  # an op whose value comes out of another node than its own

    def output_of(self, op: Op) -> str | int:
        return self.outputs.get(op) or output_socket(op)

    def node_const(self, op: Op) -> None:
        self.depth[op] = 0  # an input value, a group input or nothing: no node of its own

    node_param = node_empty = node_const

    def node_switch(self, op: Op) -> None:
        self.default(op)
        self.nodes[-1]["props"].append({"prop": "input_type", "value": _switch_type(op)})

    def node_curve_to_mesh(self, op: Op) -> None:
        self.default(op)
        if _radius_upstream(NODES["curve_to_mesh"].bind(op).curve):
            node = self.nodes.pop()  # after the nodes it links from
            node["inputs"].append(self.radius_scale(op))
            self.nodes.append(node)

    def node_curve_to_points(self, op: Op) -> None:
        """Curve to Points, its Rotation output stored as the named attribute "rotation" (which the
        field input `rotation` reads, through any node after it), then Points to Vertices: PCG's
        points are mesh vertices, as the evaluator's are."""
        self.default(op)
        points = self.ids[op]
        store, vertices = f"{points}_rotation", f"{points}_vertices"
        self.extra(op, store, "GeometryNodeStoreNamedAttribute", 4)
        self.nodes[-1]["props"] = [{"prop": "data_type", "value": "FLOAT_VECTOR"}, {"prop": "domain", "value": "POINT"}]
        self.nodes[-1]["inputs"] = [
            {"socket": "Geometry", "link": points, "output": "Points"},
            {"socket": "Name", "value": "rotation"},
            {"socket": "Value", "link": points, "output": "Rotation"},
        ]
        self.extra(op, vertices, "GeometryNodePointsToVertices", 2)
        self.nodes[-1]["inputs"] = [{"socket": "Points", "link": store, "output": "Geometry"}]
        self.ids[op], self.outputs[op] = vertices, "Mesh"

    def node_rotation_stored(self, op: Op) -> None:
        self.default(op)
        self.nodes[-1]["inputs"].append({"socket": "Name", "value": "rotation"})

    def stack(self, col: int, height: float) -> tuple[float, float]:
        """Where the next node of column `col` goes: below the ones there (the column grows)."""
        top = self.column_height.get(col, 0.0)
        self.column_height[col] = top + height + _NODE_GAP
        return (col * _COLUMN_WIDTH, -top if top else 0.0)

    def extra(self, op: Op, ident: str, idname: str, sockets: int) -> None:
        """One more node in `op`'s column, below the ones there: a node that `op` is made of."""
        height = _NODE_BASE_HEIGHT + sockets * _SOCKET_HEIGHT
        location = self.stack(self.depth[op], height)
        self.nodes.append(
            {
                "id": ident,
                "idname": idname,
                "label": "",
                "props": [],
                "inputs": [],
                "location": location,
                "size": (_NODE_WIDTH, height),
            }
        )

    def radius_scale(self, op: Op) -> dict[str, Any]:
        """Blender 5.0's Curve to Mesh no longer scales the profile by the curve's radius, as 4.2's
        does: its `Scale` input reads the radius, or 1 where the curve has none (the Radius node
        would read 0 there). 4.2 has no such socket: the nodes are made, the link only where it is."""
        col = self.depth[op] - 1  # both in the column before, one above the other
        height = _NODE_BASE_HEIGHT + 4 * _SOCKET_HEIGHT
        named_at, switch_at = self.stack(col, height), self.stack(col, height)
        named, switch = f"{self.ids[op]}_radius", f"{self.ids[op]}_scale"
        common = {"label": "", "size": (_NODE_WIDTH, height), "optional": True}
        self.nodes.append(
            {
                "id": named,
                "idname": "GeometryNodeInputNamedAttribute",
                "props": [{"prop": "data_type", "value": "FLOAT"}],
                "inputs": [{"socket": "Name", "value": "radius"}],
                "location": named_at,
                **common,
            }
        )
        self.nodes.append(
            {
                "id": switch,
                "idname": "GeometryNodeSwitch",
                "props": [{"prop": "input_type", "value": "FLOAT"}],
                "inputs": [
                    {"socket": "Switch", "link": named, "output": "Exists"},
                    {"socket": "False", "value": 1.0},
                    {"socket": "True", "link": named, "output": "Attribute"},
                ],
                "location": switch_at,
                **common,
            }
        )
        return {"socket": "Scale", "link": switch, "output": "Output", "if_present": True}

    def default(self, op: Op) -> None:
        nd = NODES[op.name]
        bl = nd.blender
        assert bl is not None, op.name  # supports() refused it before
        self.ids[op] = f"n{len(self.nodes)}"
        # Layout: a column per depth (longest path from an input), stacked by estimated height.
        col = self.depth[op] = 1 + max((self.depth[o] for o in op.operands), default=0)
        height = _NODE_BASE_HEIGHT + _SOCKET_HEIGHT * (len(nd.inputs) + len(bl.fixed) + 2 + len(nd.options))
        location = self.stack(col, height)
        self.nodes.append(
            {
                "id": self.ids[op],
                "idname": bl.idname,
                "label": self.program.names.get(op, ""),
                "props": _props(op, nd, bl),
                "inputs": self.inputs(op, nd, bl),
                "location": location,
                "size": (_NODE_WIDTH, height),
            }
        )

    def inputs(self, op: Op, nd: NodeDef, bl: Blender) -> list[dict[str, Any]]:
        inputs: list[dict[str, Any]] = [{"socket": s, "value": _json_value(v), "fixed": True} for s, v in bl.fixed]
        declared = [nd.inputs[0]] * len(op.operands) if nd.variadic else list(nd.inputs)
        hidden = {name for option, values, name in bl.hidden if op.attr(option) in values}
        for inp, operand in zip(declared, op.operands, strict=True):
            if inp.name in hidden and operand.name == "const":
                continue
            socket: str | int | None = inp.socket
            for option, values, name, target in bl.reroute:
                if name == inp.name and op.attr(option) in values:
                    socket = target
            assert socket is not None, (op.name, inp.name)
            if operand.name == "const" and inp.implicit is not None:
                inputs.append(self.constant_link(op, socket, operand.value))
            elif operand.name == "const":
                inputs.append({"socket": socket, "value": _json_value(operand.value)})
            elif operand.name == "param":
                inputs.append({"socket": socket, "param": operand.attr("name")})
            elif operand.name != "empty":
                entry = {"socket": socket, "link": self.ids[operand], "output": self.output_of(operand)}
                if nd.variadic or any(target == socket for _, _, _, target in bl.reroute):
                    entry["multi"] = True  # several links into one multi-input socket
                inputs.append(entry)
        return inputs

    def constant_link(self, op: Op, socket: str | int, value: Any) -> dict[str, Any]:
        """A link from an Integer node: a socket with an implicit field (Random Value's ID) ignores
        the value set on it and reads the index, so a constant must come in through a link."""
        ident = f"{self.ids[op]}_{socket}".replace(" ", "_")
        location = self.stack(self.depth[op] - 1, _NODE_BASE_HEIGHT)
        self.nodes.append(
            {
                "id": ident,
                "idname": "FunctionNodeInputInt",
                "label": "",
                "props": [{"prop": "integer", "value": value}],
                "inputs": [],
                "location": location,
                "size": (_NODE_WIDTH, _NODE_BASE_HEIGHT),
            }
        )
        return {"socket": socket, "link": ident, "output": "Integer"}


def _radius_upstream(op: Op) -> bool:
    """Whether a set_curve_radius may have set the radius of the curve `op` makes."""
    seen: set[Op] = set()
    stack = [op]
    while stack:
        o = stack.pop()
        if o.name == "set_curve_radius":
            return True
        if o not in seen:
            seen.add(o)
            stack.extend(x for x in o.operands if isinstance(x.type, GeometryType))
    return False


def _props(op: Op, nd: NodeDef, bl: Blender) -> list[dict[str, Any]]:
    props: list[dict[str, Any]] = [{"prop": k, "value": v} for k, v in bl.props]
    for prop, menu, label in bl.menus:
        next(p for p in props if p["prop"] == prop).update(menu=menu, label=label)
    for opt in nd.options:
        if opt.prop is not None:
            choice = op.attr(opt.name)
            entry: dict[str, Any] = {"prop": opt.prop, "value": opt.blender_value(choice)}
            if opt.menu is not None:
                entry.update(menu=opt.menu[0], label=opt.menu_label(choice))
            props.append(entry)
    return props


def blender_graph(program: Program) -> dict[str, Any]:
    """The graph of a program; nodes without a single Blender node are legalized away first."""
    program = run_pipeline(program, PipelineOptions(native=frozenset()))
    program = check(BLENDER_NODES, program)  # PCG340 for what has no Blender node (render comes here too)
    builder = GraphBuilder(program)
    builder.run()
    ids, nodes, column_height = builder.ids, builder.nodes, builder.column_height
    params = [
        {
            "name": p.name,
            "socket_type": _SOCKET_TYPES[p.type.name],
            "default": _json_value(p.default),
            "min": p.min,
            "max": p.max,
            "description": p.description or p.display_label,
        }
        for p in program.params
    ]
    out = program.output
    output: dict[str, Any] = {}
    if out.name == "param":
        output = {"param": out.attr("name")}
    elif out.name != "empty":
        output = {"link": ids[out], "output": builder.output_of(out)}
    last = max(column_height, default=0) + 1
    return {
        "name": program.name,
        "params": params,
        "nodes": nodes,
        "output": output,
        "input_location": (0.0, 0.0),
        "output_location": (last * _COLUMN_WIDTH, 0.0),
    }
