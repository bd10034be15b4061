"""Common mistakes and the hint that fixes each: names people bring from OpenSCAD, three.js or
Blender's Python, where PCG (which uses Blender's node names) says something else.

Data only: the lowering looks a name up here before falling back to did-you-mean, and
tests/test_lower.py checks every entry against the node table, which stays the one source of
truth for the real names (a wrong name here must not be a real one, a right name must be).
"""

from __future__ import annotations

_MOVE = "move geometry with T(g, x, y, z), or transform(g, translation=(x, y, z))"
_ROTATE = "rotate geometry with R(g, x, y, z) in degrees, or transform(g, rotation=(x, y, z)) in radians"
_SCALE = "scale geometry with S(g, s) or S(g, x, y, z), or transform(g, scale=(x, y, z))"

# A node name, called where it does not exist (PCG012) or given geometry it does not take (PCG020).
NODES: dict[str, str] = {
    "translate": _MOVE,
    "translation": _MOVE,
    "move": _MOVE,
    "rotate": _ROTATE,
    "rotation": _ROTATE,
    "scale": _SCALE,  # a node (a vector times a number), but not one that takes geometry
    "resize": _SCALE,
    "add": "combine geometry with join(a, b), or boolean(a, b) for a solid union",
    "subtract": 'cut geometry with difference(a, b), or boolean(a, b, operation="difference")',
    "merge": "combine geometry with join(a, b)",
    "plane": "grid(size_x=…, size_y=…) is a flat rectangle of faces",
    "square": "rectangle(width, height) is a curve; fill(rectangle(…)) is its face",
    "polygon": 'circle(radius, vertices=n, fill="ngon") is a regular n-sided face',
    "repeat": "array(geometry, count=n, offset=(x, y, z))",
}

# (node, argument) -> (the node's own argument, what it is). Nodes by their PCG name.
ARGUMENTS: dict[tuple[str, str], tuple[str, str]] = {
    ("cylinder", "height"): ("depth", "its length along Z, Blender's name"),
    ("cylinder", "length"): ("depth", "its length along Z, Blender's name"),
    ("cylinder", "h"): ("depth", "its length along Z, Blender's name"),
    ("cylinder", "r"): ("radius", "the radius"),
    ("cylinder", "segments"): ("vertices", "the number of vertices around it"),
    ("cylinder", "sides"): ("vertices", "the number of vertices around it"),
    ("cylinder", "resolution"): ("vertices", "the number of vertices around it"),
    ("cone", "height"): ("depth", "its length along Z, Blender's name"),
    ("cone", "length"): ("depth", "its length along Z, Blender's name"),
    ("cone", "h"): ("depth", "its length along Z, Blender's name"),
    ("cone", "radius"): ("radius_bottom", "the radius at its base (radius_top is the tip's)"),
    ("cone", "r1"): ("radius_bottom", "the radius at its base"),
    ("cone", "r2"): ("radius_top", "the radius at its tip"),
    ("cone", "segments"): ("vertices", "the number of vertices around it"),
    ("cone", "sides"): ("vertices", "the number of vertices around it"),
    ("cube", "width"): ("size", "a vector: size=(width, depth, height)"),
    ("cube", "height"): ("size", "a vector: size=(width, depth, height)"),
    ("cube", "depth"): ("size", "a vector: size=(width, depth, height)"),
    ("cube", "length"): ("size", "a vector: size=(width, depth, height)"),
    ("cube", "dimensions"): ("size", "a vector: size=(width, depth, height)"),
    ("uv_sphere", "subdivisions"): ("segments", "vertices around it, rings pole to pole; ico_sphere subdivides"),
    ("uv_sphere", "r"): ("radius", "the radius"),
    ("uv_sphere", "vertices"): ("segments", "vertices around it, with rings from pole to pole"),
    ("ico_sphere", "segments"): ("subdivisions", "how often the icosahedron is subdivided"),
    ("ico_sphere", "r"): ("radius", "the radius"),
    ("torus", "radius"): ("major_radius", "the ring's radius (minor_radius is the tube's)"),
    ("circle", "segments"): ("vertices", "the number of vertices around it"),
    ("circle", "resolution"): ("vertices", "the number of vertices around it"),
    ("curve_circle", "vertices"): ("resolution", "the number of points around it"),
    ("curve_circle", "segments"): ("resolution", "the number of points around it"),
    ("rectangle", "length"): ("height", "its size along Y"),
    ("grid", "width"): ("size_x", "its size along X (size_y along Y)"),
    ("grid", "height"): ("size_y", "its size along Y"),
    ("extrude", "depth"): ("height", "the distance the faces move"),
    ("extrude", "distance"): ("height", "the distance the faces move"),
    ("extrude", "thickness"): ("height", "the distance the faces move"),
    ("array", "spacing"): ("offset", "the vector from one copy to the next"),
    ("array", "n"): ("count", "the number of copies"),
    ("transform", "translate"): ("translation", "a vector"),
    ("transform", "position"): ("translation", "a vector"),
    ("transform", "location"): ("translation", "a vector"),
    ("transform", "rotate"): ("rotation", "Euler XYZ in radians; R(g, x, y, z) takes degrees"),
}


def node_hint(name: str) -> str | None:
    return NODES.get(name)


def argument_hint(node: str, argument: str, called: str) -> str | None:
    """The hint for `called(argument=…)`, where `called` is `node` or one of its aliases."""
    entry = ARGUMENTS.get((node, argument))
    if entry is None:
        return None
    right, what = entry
    return f"{called} calls it '{right}' ({what}): {called}({right}=…)"
