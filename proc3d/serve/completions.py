"""What the code pane completes: PCG's function names and their keyword arguments, from the node table."""

from __future__ import annotations

from proc3d.ir.core import format_value
from proc3d.ir.table import FUNCTIONS


def node_catalogue() -> list[dict[str, object]]:
    out: list[dict[str, object]] = []
    for name in sorted(FUNCTIONS):
        node = FUNCTIONS[name][0]
        inputs = [
            {"name": i.name, "type": str(i.type), "default": None if i.default is None else format_value(i.default)}
            for i in node.inputs
        ]
        inputs += [{"name": o.name, "type": "option", "default": None} for o in node.options]
        out.append({"name": name, "category": node.category, "doc": node.doc.split("\n")[0], "inputs": inputs})
    return out
