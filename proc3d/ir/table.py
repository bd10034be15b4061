"""The node table: one declarative entry per PCG node. The single source of truth.

The type checker, the lowering of calls, constant folding, docs/nodes.md and (later) every emitter
read these entries; nothing else states a node's inputs, defaults, types or Blender mapping.

Math comes in families (float, vector) built from one row per operation, so each operation is still
stated once. Angles are degrees in PCG and radians here and in Blender: inputs marked `angle=True`
are converted by the lowering.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

from proc3d.ir import blender_hash as bh
from proc3d.ir import safe_math as sm
from proc3d.ir.schema import EMPTY_GEOMETRY, Alias, Blender, Build, In, NodeDef, Opt, Sugar, Traits
from proc3d.ir.types import (
    ANY,
    BOOL,
    CURVE,
    EMPTY,
    FLOAT,
    GEOMETRY,
    INT,
    MESH,
    VECTOR,
    GeometryType,
    ScalarType,
    Type,
    assignable,
    field_of,
    single,
)

if TYPE_CHECKING:
    from proc3d.ir.core import AttrValue, Op, Value

# ── result-type rules ──────────────────────────────────────────────────────────────────────────


def _same_as_first(types: Sequence[Type], attrs: Mapping[str, object]) -> Type | str:
    return types[0]


def _realized_first(types: Sequence[Type], attrs: Mapping[str, object]) -> Type | str:
    t = types[0]
    return t.realized() if isinstance(t, GeometryType) else t


def _join(types: Sequence[Type], attrs: Mapping[str, object]) -> Type | str:
    out = EMPTY
    for t in types:
        if not isinstance(t, GeometryType):
            return f"join takes geometry, got {t}"
        out = out.union(t)
    return out


def _switch(types: Sequence[Type], attrs: Mapping[str, object]) -> Type | str:
    _, on_true, on_false = types
    if isinstance(on_true, GeometryType) and isinstance(on_false, GeometryType):
        return on_true.union(on_false)
    if isinstance(on_false, GeometryType) and not on_false.kinds and isinstance(on_true, ScalarType):
        return f"a switch between {on_true} values needs both branches: switch(condition, a, b)"
    if on_true == on_false:
        return on_true
    if {on_true, on_false} == {INT, FLOAT}:
        return FLOAT
    return f"both branches of switch must have one type, got {on_true} and {on_false}"


def _instance(types: Sequence[Type], attrs: Mapping[str, object]) -> Type | str:
    inst = types[1]
    assert isinstance(inst, GeometryType)
    return GeometryType(frozenset({"instances"}), inst.realized().kinds)


# ── geometry nodes ─────────────────────────────────────────────────────────────────────────────

FILL_TYPE = Opt(
    "fill",
    ("ngon", "triangles", "none"),
    "ngon",
    prop="fill_type",
    blender=("NGON", "TRIANGLE_FAN", "NONE"),
    doc="how the caps are filled",
)

VERTS = "number of vertices around the circumference"
ZERO3, ONE3 = (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)

GEOMETRY_NODES: tuple[NodeDef, ...] = (
    NodeDef(
        "cube",
        "mesh primitive",
        "A box centred on the origin.",
        (
            In(
                "size",
                VECTOR,
                (1.0, 1.0, 1.0),
                min=0,
                socket="Size",
                doc="edge lengths; a number for all three",
            ),
            In("vertices_x", INT, 2, min=1, max=1000, socket="Vertices X", below="empty"),
            In("vertices_y", INT, 2, min=1, max=1000, socket="Vertices Y", below="empty"),
            In("vertices_z", INT, 2, min=1, max=1000, socket="Vertices Z", below="empty"),
        ),
        MESH,
        aliases=(Alias("box"),),
        blender=Blender("GeometryNodeMeshCube", output="Mesh"),
    ),
    NodeDef(
        "cylinder",
        "mesh primitive",
        "A cylinder along Z, centred on the origin.",
        (
            In("radius", FLOAT, 1.0, min=0, socket="Radius"),
            In("depth", FLOAT, 2.0, min=0, socket="Depth", doc="height along Z"),
            In("vertices", INT, 32, min=3, max=4096, socket="Vertices", doc=VERTS, below="empty"),
            In("side_segments", INT, 1, min=1, max=512, socket="Side Segments", below="empty"),
            In("fill_segments", INT, 1, min=1, max=512, socket="Fill Segments", below="empty"),
        ),
        MESH,
        options=(FILL_TYPE,),
        blender=Blender("GeometryNodeMeshCylinder", output="Mesh", hidden=(("fill", ("none",), "fill_segments"),)),
    ),
    NodeDef(
        "cone",
        "mesh primitive",
        "A cone (or frustum) along Z standing on the XY plane: from z = 0 up to z = depth, as Blender 5.0 builds it.",
        (
            In("radius_bottom", FLOAT, 1.0, min=0, socket="Radius Bottom"),
            In("radius_top", FLOAT, 0.0, min=0, socket="Radius Top"),
            In("depth", FLOAT, 2.0, min=0, socket="Depth"),
            In("vertices", INT, 32, min=3, max=4096, socket="Vertices", doc=VERTS, below="empty"),
            In("side_segments", INT, 1, min=1, max=512, socket="Side Segments", below="empty"),
            In("fill_segments", INT, 1, min=1, max=512, socket="Fill Segments", below="empty"),
        ),
        MESH,
        options=(FILL_TYPE,),
        blender=Blender("GeometryNodeMeshCone", output="Mesh", hidden=(("fill", ("none",), "fill_segments"),)),
    ),
    NodeDef(
        "uv_sphere",
        "mesh primitive",
        "A UV sphere centred on the origin.",
        (
            In("radius", FLOAT, 1.0, min=0, socket="Radius"),
            In("segments", INT, 32, min=3, max=1024, socket="Segments", doc="vertical cuts", below="empty"),
            In("rings", INT, 16, min=2, max=1024, socket="Rings", doc="horizontal cuts", below="empty"),
        ),
        MESH,
        aliases=(Alias("sphere"),),
        blender=Blender("GeometryNodeMeshUVSphere", output="Mesh"),
    ),
    NodeDef(
        "ico_sphere",
        "mesh primitive",
        "An icosphere centred on the origin.",
        (
            In("radius", FLOAT, 1.0, min=0, socket="Radius"),
            # Blender's own cap is 10 (the kernel applies it); 7 keeps a literal under 200,000 vertices.
            In("subdivisions", INT, 1, min=1, max=7, socket="Subdivisions", below="clamp"),
        ),
        MESH,
        blender=Blender("GeometryNodeMeshIcoSphere", output="Mesh"),
    ),
    NodeDef(
        "grid",
        "mesh primitive",
        "A flat grid in the XY plane, centred on the origin.",
        (
            In("size_x", FLOAT, 1.0, min=0, socket="Size X"),
            In("size_y", FLOAT, 1.0, min=0, socket="Size Y"),
            In("vertices_x", INT, 3, min=1, max=10000, socket="Vertices X", below="empty"),
            In("vertices_y", INT, 3, min=1, max=10000, socket="Vertices Y", below="empty"),
        ),
        MESH,
        blender=Blender("GeometryNodeMeshGrid", output="Mesh"),
    ),
    NodeDef(
        "circle",
        "mesh primitive",
        "A mesh circle in the XY plane: a ring of edges, or a filled disc.",
        (
            In("radius", FLOAT, 1.0, min=0, socket="Radius"),
            In("vertices", INT, 32, min=3, max=4096, socket="Vertices", below="empty"),
        ),
        MESH,
        options=(
            Opt(
                "fill",
                ("none", "ngon", "triangles"),
                "none",
                prop="fill_type",
                blender=("NONE", "NGON", "TRIANGLE_FAN"),
            ),
        ),
        blender=Blender("GeometryNodeMeshCircle", output="Mesh"),
    ),
    NodeDef(
        "line",
        "mesh primitive",
        "A line of `count` mesh points from `start`, each `offset` from the last.",
        (
            In("count", INT, 10, min=1, max=100000, socket="Count", below="empty"),
            In("start", VECTOR, (0.0, 0.0, 0.0), socket="Start Location"),
            In("offset", VECTOR, (0.0, 0.0, 1.0), socket="Offset"),
        ),
        MESH,
        blender=Blender("GeometryNodeMeshLine", output="Mesh", props=(("mode", "OFFSET"), ("count_mode", "TOTAL"))),
    ),
    NodeDef(
        "rectangle",
        "curve primitive",
        "A closed rectangular curve (Blender's Quadrilateral) in the XY plane, centred on the origin.",
        (
            In("width", FLOAT, 2.0, min=0, socket="Width", doc="along X", below="clamp"),
            In("height", FLOAT, 2.0, min=0, socket="Height", doc="along Y", below="clamp"),
        ),
        CURVE,
        aliases=(Alias("quadrilateral"),),
        blender=Blender("GeometryNodeCurvePrimitiveQuadrilateral", output="Curve", props=(("mode", "RECTANGLE"),)),
    ),
    NodeDef(
        "curve_circle",
        "curve primitive",
        "A closed circular poly curve in the XY plane.",
        (
            In("radius", FLOAT, 1.0, min=0, socket="Radius"),
            In("resolution", INT, 32, min=3, max=4096, socket="Resolution", below="clamp"),
        ),
        CURVE,
        blender=Blender("GeometryNodeCurvePrimitiveCircle", output="Curve", props=(("mode", "RADIUS"),)),
    ),
    NodeDef(
        "curve_line",
        "curve primitive",
        "A straight curve segment from `start` to `end`.",
        (
            In("start", VECTOR, (0.0, 0.0, 0.0), socket="Start"),
            In("end", VECTOR, (0.0, 0.0, 1.0), socket="End"),
        ),
        CURVE,
        blender=Blender("GeometryNodeCurvePrimitiveLine", output="Curve", props=(("mode", "POINTS"),)),
    ),
    NodeDef(
        "arc",
        "curve primitive",
        "An open circular arc (a poly curve) in the XY plane, around the origin, counter-clockwise from `start_angle`.",
        (
            In("radius", FLOAT, 1.0, min=0, socket="Radius"),
            In("start_angle", FLOAT, 0.0, socket="Start Angle", angle=True, doc="degrees, from +X"),
            In("sweep_angle", FLOAT, 315.0, socket="Sweep Angle", angle=True, doc="degrees; negative is clockwise"),
            In("resolution", INT, 16, min=2, max=256, socket="Resolution", doc="number of points", below="clamp"),
            In("connect_center", BOOL, False, socket="Connect Center", doc="close it through the origin"),
            In("invert", BOOL, False, socket="Invert Arc", doc="the other part of the circle instead"),
        ),
        CURVE,
        blender=Blender("GeometryNodeCurveArc", output="Curve", props=(("mode", "RADIUS"),)),
    ),
    NodeDef(
        "transform",
        "geometry",
        "Scale, then rotate (Euler XYZ, degrees), then translate. `T`, `R` and `S` are its shorthands.",
        (
            In("geometry", GEOMETRY, socket="Geometry"),
            In("translation", VECTOR, (0.0, 0.0, 0.0), socket="Translation"),
            In("rotation", VECTOR, (0.0, 0.0, 0.0), socket="Rotation", angle=True, doc="degrees"),
            In("scale", VECTOR, (1.0, 1.0, 1.0), socket="Scale"),
        ),
        _same_as_first,
        "same as `geometry`",
        blender=Blender("GeometryNodeTransform", output="Geometry"),
        traits=(Traits(identity_at_defaults=True, empty_if=("geometry",)),),
    ),
    NodeDef(
        "join",
        "geometry",
        "All its inputs together, in order. `join()` is empty geometry.",
        (In("geometry", GEOMETRY, socket="Geometry"),),
        _join,
        "the union of its inputs' kinds",
        variadic=True,
        blender=Blender("GeometryNodeJoinGeometry", output="Geometry"),  # variadic: one multi-input socket
    ),
    NodeDef(
        "switch",
        "geometry",
        "`on_true` when `condition` holds, else `on_false` (nothing, for geometry, when left out).",
        (
            In("condition", BOOL, socket="Switch"),
            In("on_true", ANY, socket="True"),
            In("on_false", ANY, socket="False", optional_geometry=True, doc="nothing, for geometry"),
        ),
        _switch,
        "the type of its branches",
        aliases=(Alias("if_else"),),
        blender=Blender("GeometryNodeSwitch", output="Output"),
    ),
    NodeDef(
        "instance",
        "instances",
        "An instance of `instance` on every point of `points` (mesh vertices, curve points).",
        (
            In("points", GEOMETRY, socket="Points"),
            In("instance", GEOMETRY, socket="Instance"),
            In("rotation", VECTOR, ZERO3, socket="Rotation", angle=True, doc="degrees, per point", field=True),
            In("scale", VECTOR, ONE3, socket="Scale", doc="per point", field=True),
            In("selection", BOOL, True, socket="Selection", doc="which points get a copy", field=True),
        ),
        _instance,
        "instances of `instance`",
        traits=(Traits(empty_if=("points", "instance")),),
        aliases=(Alias("instance_on_points"),),
        blender=Blender(
            "GeometryNodeInstanceOnPoints",
            output="Instances",
            fixed=(("Pick Instance", False), ("Instance Index", 0)),
        ),
    ),
    NodeDef(
        "realize",
        "instances",
        "Turns instances into real geometry. `out` does this implicitly.",
        (In("geometry", GEOMETRY, socket="Geometry"),),
        _realized_first,
        "`geometry` with its instances made real",
        aliases=(Alias("realize_instances"),),
        blender=Blender("GeometryNodeRealizeInstances", output="Geometry"),
    ),
    NodeDef(
        "extrude",
        "mesh",
        "Extrudes every face of `mesh` along its normal by `height`; the faces move to the top.",
        (
            In("mesh", MESH, socket="Mesh"),
            In("height", FLOAT, 1.0, socket="Offset Scale"),
            In("individual", BOOL, False, socket="Individual", doc="extrude each face on its own"),
        ),
        MESH,
        blender=Blender("GeometryNodeExtrudeMesh", output="Mesh", props=(("mode", "FACES"),)),
        traits=(Traits(empty_if=("mesh",)),),
    ),
    NodeDef(
        "fillet",
        "curve",
        "Rounds the corners of a curve with arcs of `count` segments.",
        (
            In("curve", CURVE, socket="Curve"),
            In("radius", FLOAT, 0.25, min=0, socket="Radius"),
            In("count", INT, 1, min=1, max=1000, socket="Count", doc="segments per corner", below="unchanged"),
            In("limit_radius", BOOL, False, socket="Limit Radius"),
        ),
        CURVE,
        aliases=(Alias("fillet_curve"),),
        traits=(Traits(empty_if=("curve",)),),
        blender=Blender(
            "GeometryNodeFilletCurve", output="Curve", props=(("mode", "POLY"),), menus=(("mode", "Mode", "Poly"),)
        ),
    ),
    NodeDef(
        "fill",
        "curve",
        "Fills a closed curve with a flat face.",
        (In("curve", CURVE, socket="Curve"),),
        MESH,
        options=(
            Opt(
                "mode",
                ("ngons", "triangles"),
                "ngons",
                prop="mode",
                blender=("NGONS", "TRIANGLES"),
                menu=("Mode", ("N-gons", "Triangles")),
            ),
        ),
        aliases=(Alias("fill_curve"),),
        traits=(Traits(empty_if=("curve",)),),
        blender=Blender("GeometryNodeFillCurve", output="Mesh"),
    ),
    NodeDef(
        "curve_to_mesh",
        "curve",
        "Sweeps `profile` along `curve`; without a profile, the curve becomes a chain of edges.",
        (
            In("curve", CURVE, socket="Curve"),
            In("profile", CURVE, socket="Profile Curve", optional_geometry=True),
            In("fill_caps", BOOL, False, socket="Fill Caps"),
        ),
        MESH,
        blender=Blender("GeometryNodeCurveToMesh", output="Mesh"),
        traits=(Traits(empty_if=("curve",)),),
    ),
    NodeDef(
        "boolean",
        "mesh",
        "A mesh boolean of `a` and `b`: union, difference (a minus b) or intersect.",
        (In("a", MESH, socket="Mesh 1"), In("b", MESH, socket="Mesh 2")),
        MESH,
        options=(
            Opt(
                "operation",
                ("difference", "union", "intersect"),
                "difference",
                prop="operation",
                blender=("DIFFERENCE", "UNION", "INTERSECT"),
            ),
        ),
        aliases=(
            Alias("union", (("operation", "union"),)),
            Alias("difference", (("operation", "difference"),)),
            Alias("intersect", (("operation", "intersect"),)),
        ),
        traits=(
            Traits(commutative=True, identity=("b", EMPTY_GEOMETRY), when=("operation", "union")),
            Traits(identity=("b", EMPTY_GEOMETRY), empty_if=("a",), when=("operation", "difference")),
            Traits(empty_if=("a", "b"), when=("operation", "intersect")),
        ),
        blender=Blender(
            "GeometryNodeMeshBoolean",
            output="Mesh",
            props=(("solver", "EXACT"),),
            reroute=(("operation", ("union", "intersect"), "a", "Mesh 2"),),
        ),
    ),
    NodeDef(
        "flip_faces",
        "mesh",
        "Reverses the winding (and so the normal) of every face.",
        (In("mesh", GEOMETRY, socket="Mesh"),),
        _same_as_first,
        "same as `mesh`",
        blender=Blender("GeometryNodeFlipFaces", output="Mesh"),
        traits=(Traits(involution=True, empty_if=("mesh",)),),
    ),
    NodeDef(
        "merge_by_distance",
        "mesh",
        "Merges the mesh vertices (and points) that lie within `distance` of each other; each cluster keeps its first.",
        (
            In("geometry", GEOMETRY, socket="Geometry"),
            In("distance", FLOAT, 0.001, min=0, socket="Distance", doc="merge vertices closer than this"),
        ),
        _same_as_first,
        "same as `geometry`",
        traits=(Traits(empty_if=("geometry",)),),
        # Mode All (Blender's default): a property in 4.2, a menu socket in 5.0.
        blender=Blender(
            "GeometryNodeMergeByDistance",
            output="Geometry",
            props=(("mode", "ALL"),),
            menus=(("mode", "Mode", "All"),),
            fixed=(("Selection", True),),
        ),
    ),
    NodeDef(
        "subdivide_mesh",
        "mesh",
        "Splits every face into quads `level` times (simple subdivision: the shape does not change).",
        (
            In("mesh", MESH, socket="Mesh"),
            # node_geo_mesh_subdivide.cc: Level is 0 to 6. Measured: a computed value below 0 is 0 (the
            # mesh unchanged); above 6 it is used as it is (4.2 stops at 11, 5.0 does not).
            In("level", INT, 1, min=0, max=6, socket="Level", doc="times each face is split", below="clamp"),
        ),
        MESH,
        aliases=(Alias("subdivide"),),
        traits=(Traits(empty_if=("mesh",)),),
        blender=Blender("GeometryNodeSubdivideMesh", output="Mesh"),
    ),
    NodeDef(
        "convex_hull",
        "mesh",
        "The smallest convex mesh around the vertices and curve points of `geometry` (instances: realize them first).",
        (In("geometry", GEOMETRY, socket="Geometry"),),
        MESH,
        aliases=(Alias("hull"),),
        traits=(Traits(empty_if=("geometry",)),),
        blender=Blender("GeometryNodeConvexHull", output="Convex Hull"),
    ),
    NodeDef(
        "mesh_to_curve",
        "mesh",
        "The edges of a mesh as poly splines: each chain of edges one spline, closed where it forms a loop.",
        (In("mesh", MESH, socket="Mesh"),),
        CURVE,
        traits=(Traits(empty_if=("mesh",)),),
        # Mode Edges: 5.0 added the property (Edges, Faces); 4.2 has only edges.
        blender=Blender("GeometryNodeMeshToCurve", output="Curve", fixed=(("Selection", True),)),
    ),
    # Curves of issue 16. Sockets, defaults and ranges read from Blender's source
    # (node_geo_curve_primitive_*.cc, node_geo_curve_resample.cc, node_geo_curve_trim.cc) and
    # measured in bpy 5.0.1 and 4.2.0: the same in both but for Resample Curve's mode, a node
    # property in 4.2 and a menu socket in 5.0.
    NodeDef(
        "spiral",
        "curve primitive",
        "An open spiral (a poly curve) around Z, from `start_radius` at z = 0 to `end_radius` at z = `height`, "
        "clockwise seen from above (counter-clockwise when `reverse`).",
        (
            In("resolution", INT, 32, min=1, max=1024, socket="Resolution", doc="points per turn", below="clamp"),
            # No turn is no curve at all in Blender (rotations <= 0 gives nothing).
            In("rotations", FLOAT, 2.0, min=0, socket="Rotations", doc="turns", below="empty"),
            In("start_radius", FLOAT, 1.0, socket="Start Radius"),
            In("end_radius", FLOAT, 2.0, socket="End Radius"),
            In("height", FLOAT, 2.0, socket="Height"),
            In("reverse", BOOL, False, socket="Reverse", doc="counter-clockwise"),
        ),
        CURVE,
        blender=Blender("GeometryNodeCurveSpiral", output="Curve"),
    ),
    NodeDef(
        "star",
        "curve primitive",
        "A closed star (a poly curve) in the XY plane: `points` tips on the outer circle, the first on +X, "
        "and as many points between them on the inner circle.",
        (
            In("points", INT, 8, min=3, max=256, socket="Points", doc="tips", below="clamp"),
            In("inner_radius", FLOAT, 1.0, min=0, socket="Inner Radius", below="clamp"),
            In("outer_radius", FLOAT, 2.0, min=0, socket="Outer Radius", below="clamp"),
            In("twist", FLOAT, 0.0, socket="Twist", angle=True, doc="degrees the inner points turn counter-clockwise"),
        ),
        CURVE,
        blender=Blender("GeometryNodeCurveStar", output="Curve"),
    ),
    NodeDef(
        "quadratic_bezier",
        "curve primitive",
        "An open parabola (a poly curve) from `start` to `end`, pulled towards `middle`.",
        (
            In("resolution", INT, 16, min=3, max=256, socket="Resolution", doc="number of segments", below="clamp"),
            In("start", VECTOR, (-1.0, 0.0, 0.0), socket="Start"),
            In("middle", VECTOR, (0.0, 2.0, 0.0), socket="Middle", doc="the control point"),
            In("end", VECTOR, (1.0, 0.0, 0.0), socket="End"),
        ),
        CURVE,
        blender=Blender("GeometryNodeCurveQuadraticBezier", output="Curve"),
    ),
    NodeDef(
        "resample_curve",
        "curve",
        "Each spline of `curve` as `count` points evenly spaced along it (the ends kept on an open one).",
        (
            In("curve", CURVE, socket="Curve"),
            In("count", INT, 10, min=1, max=100000, socket="Count", doc="points per spline", below="clamp"),
        ),
        CURVE,
        traits=(Traits(empty_if=("curve",)),),
        blender=Blender(
            "GeometryNodeResampleCurve", output="Curve", props=(("mode", "COUNT"),), menus=(("mode", "Mode", "Count"),)
        ),
    ),
    NodeDef(
        "curve_to_points",
        "curve",
        "Each spline of `curve` as `count` points evenly spaced along it (the ends kept on an open one), "
        "as mesh vertices without edges; each keeps the curve's turn there, which `rotation` reads: +Z along "
        "the curve, +X along its normal, so `instance(curve_to_points(c), s, rotation=rotation)` follows it.",
        (
            In("curve", CURVE, socket="Curve"),
            # Blender's Count socket stops at 2; a count computed below that is clamped to it here.
            In("count", INT, 10, min=2, max=100000, socket="Count", doc="points per spline", below="clamp"),
        ),
        MESH,
        traits=(Traits(empty_if=("curve",)),),
        # The Points go on through Store Named Attribute ("rotation", from the node's Rotation) and
        # Points to Vertices: blender_graph.GraphBuilder.node_curve_to_points.
        blender=Blender("GeometryNodeCurveToPoints", output="Points", props=(("mode", "COUNT"),)),
    ),
    NodeDef(
        "trim_curve",
        "curve",
        "The part of each spline of `curve` between the factors `start` and `end` of its length; "
        "a closed one is opened, and wraps around when `end` is before `start`.",
        (
            In("curve", CURVE, socket="Curve"),
            # Blender clamps the lengths these give to the spline's, but compares the raw factors
            # (an open spline's end at or before its start is one point): the kernel does the same.
            In("start", FLOAT, 0.0, min=0, max=1, socket="Start", doc="factor of the length"),
            In("end", FLOAT, 1.0, min=0, max=1, socket="End", doc="factor of the length"),
        ),
        CURVE,
        traits=(Traits(empty_if=("curve",)),),
        blender=Blender("GeometryNodeTrimCurve", output="Curve", props=(("mode", "FACTOR"),)),
    ),
)


# ── nodes that evaluate fields on the elements of their geometry ───────────────────────────────

_SELECTION = In("selection", BOOL, True, socket="Selection", doc="which elements change", field=True)
_LOCAL = In("local_space", BOOL, True, socket="Local Space", doc="in each instance's own frame")

FIELD_NODES: tuple[NodeDef, ...] = (
    NodeDef(
        "set_position",
        "fields",
        "Moves the points of a mesh or curve (or the origins of instances): each selected one to "
        "`position`, then by `offset`.",
        (
            In("geometry", GEOMETRY, socket="Geometry"),
            _SELECTION,
            In(
                "position", VECTOR, socket="Position", implicit="position", doc="where it goes; where it is", field=True
            ),
            In("offset", VECTOR, ZERO3, socket="Offset", doc="added to the position", field=True),
        ),
        _same_as_first,
        "same as `geometry`",
        traits=(Traits(empty_if=("geometry",)),),
        blender=Blender("GeometryNodeSetPosition", output="Geometry"),
    ),
    NodeDef(
        "set_curve_radius",
        "fields",
        "Sets the radius of each selected point of `curve`: `curve_to_mesh` scales its profile by it "
        "there, so a field tapers a tube. A curve whose radius was never set sweeps at scale 1; once "
        "set, a point left out of `selection` has radius 0 (Blender's).",
        (
            In("curve", CURVE, socket="Curve"),
            In("radius", FLOAT, socket="Radius", doc="the profile's scale at the point", field=True),
            _SELECTION,
        ),
        CURVE,
        traits=(Traits(empty_if=("curve",)),),
        blender=Blender("GeometryNodeSetCurveRadius", output="Curve"),
    ),
    NodeDef(
        "delete",
        "fields",
        "Deletes the selected elements of `domain` and what only they used (Blender's Delete Geometry, All).",
        (In("geometry", GEOMETRY, socket="Geometry"), In("selection", BOOL, True, socket="Selection", field=True)),
        _same_as_first,
        "same as `geometry`",
        options=(
            Opt(
                "domain",
                ("point", "face", "spline", "instance"),
                "point",
                prop="domain",
                blender=("POINT", "FACE", "CURVE", "INSTANCE"),
                doc="what the selection is evaluated on and deletes",
            ),
        ),
        aliases=(Alias("delete_geometry"),),
        traits=(Traits(empty_if=("geometry",)),),
        blender=Blender("GeometryNodeDeleteGeometry", output="Geometry", props=(("mode", "ALL"),)),
    ),
    NodeDef(
        "translate_instances",
        "fields",
        "Moves each selected instance by `translation` (in its own frame when `local_space`).",
        (
            In("instances", GEOMETRY, socket="Instances"),
            _SELECTION,
            In("translation", VECTOR, ZERO3, socket="Translation", field=True),
            _LOCAL,
        ),
        _same_as_first,
        "same as `instances`",
        traits=(Traits(empty_if=("instances",)),),
        blender=Blender("GeometryNodeTranslateInstances", output="Instances"),
    ),
    NodeDef(
        "rotate_instances",
        "fields",
        "Turns each selected instance by `rotation` (Euler XYZ, degrees) about `pivot`.",
        (
            In("instances", GEOMETRY, socket="Instances"),
            _SELECTION,
            In("rotation", VECTOR, ZERO3, socket="Rotation", angle=True, doc="degrees", field=True),
            In("pivot", VECTOR, ZERO3, socket="Pivot Point", field=True),
            _LOCAL,
        ),
        _same_as_first,
        "same as `instances`",
        traits=(Traits(empty_if=("instances",)),),
        blender=Blender("GeometryNodeRotateInstances", output="Instances"),
    ),
    NodeDef(
        "scale_instances",
        "fields",
        "Scales each selected instance by `scale` about `center`.",
        (
            In("instances", GEOMETRY, socket="Instances"),
            _SELECTION,
            In("scale", VECTOR, ONE3, socket="Scale", field=True),
            In("center", VECTOR, ZERO3, socket="Center", field=True),
            _LOCAL,
        ),
        _same_as_first,
        "same as `instances`",
        traits=(Traits(empty_if=("instances",)),),
        blender=Blender("GeometryNodeScaleInstances", output="Instances"),
    ),
)

# ── nodes made of other nodes ──────────────────────────────────────────────────────────────────


def _lower_torus(node: Build, ops: Sequence[Op], attrs: Mapping[str, AttrValue]) -> Op:

    major_r, minor_r, major_n, minor_n = ops
    path, profile = node("curve_circle", [major_r, major_n]), node("curve_circle", [minor_r, minor_n])
    return node("curve_to_mesh", [path, profile, _c(False)])


def _lower_mirror(node: Build, ops: Sequence[Op], attrs: Mapping[str, AttrValue]) -> Op:

    (geometry,) = ops
    flip = {"x": (-1.0, 1.0, 1.0), "y": (1.0, -1.0, 1.0), "z": (1.0, 1.0, -1.0)}[str(attrs["axis"])]
    zero = _c((0.0, 0.0, 0.0))
    mirrored = node("transform", [geometry, zero, zero, _c(flip)])
    return node("join", [geometry, node("flip_faces", [mirrored])])


def _lower_array(node: Build, ops: Sequence[Op], attrs: Mapping[str, AttrValue]) -> Op:
    from proc3d.ir.core import empty

    geometry, count, offset, rotation, scale = ops
    if count.is_const and int(count.value) < 1:  # type: ignore[arg-type]
        return empty()
    points = node("line", [count, _c((0.0, 0.0, 0.0)), offset])
    # Copy i turns by i × rotation and is scaled by scale ** i: fields over the line's points.
    i = node("index", [])
    turns = rotation if rotation.is_const and rotation.value == ZERO3 else node("vector.scale", [rotation, i])
    sizes = scale
    if not (scale.is_const and scale.value == ONE3):
        axes = [node("separate_xyz", [scale], {"axis": a}) for a in "xyz"]
        sizes = node("combine_xyz", [node("math.power", [a, i]) for a in axes])
    copies = node("instance", [points, geometry, turns, sizes, _c(True)])
    out = node("realize", [copies])
    if count.is_const:
        return out
    # A count that reaches 0 makes no copies; Mesh Line's Count starts at 1, so 0 must not reach it.
    return node("switch", [node("compare", [count, _c(0)], {"operation": ">"}), out, empty()])


# Far below any size a program means, above zero: Merge by Distance at 0 merges nothing (measured).
PRISM_WELD = 1e-6


def _lower_prism(node: Build, ops: Sequence[Op], attrs: Mapping[str, AttrValue]) -> Op:
    """The extrusion with its bottom: the fill, flipped, joined and welded to the extrusion's rim.
    Both are the same fill, so the rim's vertices coincide exactly and every edge ends up in two
    faces (tests/test_prism.py checks the STL is watertight). A negative height extrudes down:
    then the extrusion is the part turned inside out, and the fill itself faces down."""
    curve, height = ops
    face = node("fill", [curve], {"mode": "ngons"})
    top = node("extrude", [face, height, _c(False)])

    def welded(extrusion: Op, bottom: Op) -> Op:
        return node("merge_by_distance", [node("join", [extrusion, bottom]), _c(PRISM_WELD)])

    up = welded(top, node("flip_faces", [face]))
    if height.is_const:
        return up if float(height.value) >= 0 else welded(node("flip_faces", [top]), face)  # type: ignore[arg-type]
    down = welded(node("flip_faces", [top]), face)
    return node("switch", [node("compare", [height, _c(0.0)], {"operation": ">="}), up, down])


def _c(value: Value) -> Op:
    from proc3d.ir.core import const

    return const(value)


LOWERED_NODES: tuple[NodeDef, ...] = (
    NodeDef(
        "torus",
        "mesh primitive",
        "A torus around Z: a circle of radius `minor_radius` swept around one of `major_radius`.",
        (
            In("major_radius", FLOAT, 1.0, min=0),
            In("minor_radius", FLOAT, 0.25, min=0),
            In("major_segments", INT, 48, min=3, max=4096, below="clamp"),  # as its curve circles
            In("minor_segments", INT, 12, min=3, max=4096, below="clamp"),
        ),
        MESH,
        lowering=_lower_torus,
    ),
    NodeDef(
        "mirror",
        "geometry",
        "The geometry together with its mirror image across the plane through the origin normal to `axis`.",
        (In("geometry", GEOMETRY),),
        _same_as_first,
        "same as `geometry`",
        options=(Opt("axis", ("x", "y", "z"), "x"),),
        traits=(Traits(empty_if=("geometry",)),),
        lowering=_lower_mirror,
    ),
    NodeDef(
        "array",
        "geometry",
        "`count` copies of the geometry, the i-th (from 0) moved by i × `offset`, turned by i × `rotation`"
        " about its own origin and scaled by `scale` ** i: straight, radial and spiral arrays.",
        (
            In("geometry", GEOMETRY),
            In("count", INT, 2, min=0, max=100000, below="empty"),
            In("offset", VECTOR, (1.0, 0.0, 0.0)),
            In("rotation", VECTOR, ZERO3, angle=True, doc="degrees, per copy (Euler XYZ)"),
            In("scale", VECTOR, ONE3, doc="factor per copy"),
        ),
        _realized_first,
        "`geometry`, realized",
        traits=(Traits(empty_if=("geometry",)),),
        lowering=_lower_array,
    ),
    NodeDef(
        "prism",
        "curve",
        "A closed solid: the filled outline `curve` extruded up by `height`, with its bottom face (watertight).",
        (In("curve", CURVE), In("height", FLOAT, 1.0, doc="negative extrudes down")),
        MESH,
        aliases=(Alias("linear_extrude"),),
        traits=(Traits(empty_if=("curve",)),),
        lowering=_lower_prism,
    ),
)


# ── values: vectors, comparisons, logic ─────────────────────────────────────────────────────────

AXIS = Opt("axis", ("x", "y", "z"), "x", blender=("X", "Y", "Z"))

VALUE_NODES: tuple[NodeDef, ...] = (
    NodeDef(
        "combine_xyz",
        "vector",
        "A vector from three numbers. `(x, y, z)` with non-constant parts lowers to this.",
        (
            In("x", FLOAT, 0.0, socket="X"),
            In("y", FLOAT, 0.0, socket="Y"),
            In("z", FLOAT, 0.0, socket="Z"),
        ),
        VECTOR,
        fold=lambda x, y, z: (float(x), float(y), float(z)),
        blender=Blender("ShaderNodeCombineXYZ", output="Vector"),
    ),
    NodeDef(
        "separate_xyz",
        "vector",
        "One component of a vector. `v.x`, `v.y` and `v.z` lower to this.",
        (In("vector", VECTOR, socket="Vector"),),
        FLOAT,
        options=(AXIS,),
        fold=lambda v, axis: v["xyz".index(axis)],
        blender=Blender("ShaderNodeSeparateXYZ", output_from="axis"),
    ),
    NodeDef(
        "compare",
        "logic",
        "Compares two numbers. `==` and `!=` on floats allow Blender's epsilon of 0.001.",
        (In("a", FLOAT, socket="A"), In("b", FLOAT, socket="B")),
        BOOL,
        options=(
            Opt(
                "operation",
                ("<", "<=", ">", ">=", "==", "!="),
                "<",
                prop="operation",
                blender=("LESS_THAN", "LESS_EQUAL", "GREATER_THAN", "GREATER_EQUAL", "EQUAL", "NOT_EQUAL"),
            ),
        ),
        fold=lambda a, b, operation: sm.compare(a, b, operation, 0.001),
        blender=Blender(
            "FunctionNodeCompare",
            output="Result",
            props=(("data_type", "FLOAT"),),
            fixed=(("Epsilon", 0.001),),
        ),
    ),
    NodeDef(
        "logic.and",
        "logic",
        "`a and b`.",
        (In("a", BOOL, socket=0), In("b", BOOL, socket=1)),
        BOOL,
        fold=lambda a, b: bool(a and b),
        traits=(Traits(commutative=True, identity=("b", True), absorbs=("b", False, False)),),
        blender=Blender("FunctionNodeBooleanMath", output="Boolean", props=(("operation", "AND"),)),
    ),
    NodeDef(
        "logic.or",
        "logic",
        "`a or b`.",
        (In("a", BOOL, socket=0), In("b", BOOL, socket=1)),
        BOOL,
        fold=lambda a, b: bool(a or b),
        traits=(Traits(commutative=True, identity=("b", False), absorbs=("b", True, True)),),
        blender=Blender("FunctionNodeBooleanMath", output="Boolean", props=(("operation", "OR"),)),
    ),
    NodeDef(
        "logic.not",
        "logic",
        "`not a`.",
        (In("a", BOOL, socket=0),),
        BOOL,
        fold=lambda a: not a,
        traits=(Traits(involution=True),),
        blender=Blender("FunctionNodeBooleanMath", output="Boolean", props=(("operation", "NOT"),)),
    ),
    NodeDef(
        "map_range",
        "math",
        "Maps `value` linearly from [from_min, from_max] to [to_min, to_max].",
        (
            In("value", FLOAT, socket="Value"),
            In("from_min", FLOAT, 0.0, socket="From Min"),
            In("from_max", FLOAT, 1.0, socket="From Max"),
            In("to_min", FLOAT, 0.0, socket="To Min"),
            In("to_max", FLOAT, 1.0, socket="To Max"),
        ),
        FLOAT,
        options=(Opt("clamp", (True, False), True, prop="clamp"),),
        fold=lambda v, a, b, c, d, clamp: sm.map_range(v, a, b, c, d, clamp),
        blender=Blender(
            "ShaderNodeMapRange",
            output="Result",
            props=(("data_type", "FLOAT"), ("interpolation_type", "LINEAR")),
        ),
    ),
    NodeDef(
        "clamp",
        "math",
        "`value` limited to [min, max].",
        (
            In("value", FLOAT, socket="Value"),
            In("min", FLOAT, 0.0, socket="Min"),
            In("max", FLOAT, 1.0, socket="Max"),
        ),
        FLOAT,
        fold=sm.clamp,
        blender=Blender("ShaderNodeClamp", output="Result", props=(("clamp_type", "MINMAX"),)),
    ),
    NodeDef(
        "lerp",
        "math",
        "Linear interpolation from `a` (t = 0) to `b` (t = 1); t is clamped to [0, 1].",
        (
            In("a", FLOAT, socket="A_Float"),
            In("b", FLOAT, socket="B_Float"),
            In("t", FLOAT, socket="Factor_Float"),
        ),
        FLOAT,
        aliases=(Alias("mix"),),
        fold=sm.lerp,
        blender=Blender("ShaderNodeMix", output="Result_Float", props=(("data_type", "FLOAT"), ("clamp_factor", True))),
    ),
    NodeDef(
        "vector.lerp",
        "vector",
        "Componentwise linear interpolation between two vectors; t is clamped to [0, 1].",
        (
            In("a", VECTOR, socket="A_Vector"),
            In("b", VECTOR, socket="B_Vector"),
            In("t", FLOAT, socket="Factor_Float"),
        ),
        VECTOR,
        overload="lerp",
        fold=lambda a, b, t: sm.vmap(lambda x, y: sm.lerp(x, y, t), a, b),
        blender=Blender(
            "ShaderNodeMix",
            output="Result_Vector",
            props=(("data_type", "VECTOR"), ("factor_mode", "UNIFORM"), ("clamp_factor", True)),
        ),
    ),
    NodeDef(
        "int",
        "math",
        "A float turned into an int: truncated toward zero unless `mode` says otherwise.",
        (In("value", FLOAT, socket="Float"),),
        INT,
        options=(
            Opt(
                "mode",
                ("truncate", "round", "floor", "ceil"),
                "truncate",
                prop="rounding_mode",
                blender=("TRUNCATE", "ROUND", "FLOOR", "CEILING"),
            ),
        ),
        aliases=(Alias("float_to_int"),),
        fold=sm.float_to_int,
        blender=Blender("FunctionNodeFloatToInt", output="Integer"),
    ),
)


# ── math families: one row per operation ───────────────────────────────────────────────────────
# (pcg name, Blender operation, arity, fold, int-closed, doc, second input's default)

_X, _Y = In("a", FLOAT, socket=0), In("b", FLOAT, socket=1)

MATH_ROWS: tuple[tuple[str, str, int, object, bool, str], ...] = (
    ("add", "ADD", 2, lambda a, b: a + b, True, "`a + b`"),
    ("subtract", "SUBTRACT", 2, lambda a, b: a - b, True, "`a - b`"),
    ("multiply", "MULTIPLY", 2, lambda a, b: a * b, True, "`a * b`"),
    ("divide", "DIVIDE", 2, sm.divide, False, "`a / b`; 0 when b is 0"),
    ("power", "POWER", 2, sm.power, False, "`a ** b`; 0 for a negative base and a fractional exponent"),
    ("mod", "MODULO", 2, sm.fmod, True, "`a % b`, truncated (sign of a, like C's fmod); 0 when b is 0"),
    ("min", "MINIMUM", 2, min, True, "the smaller of a and b"),
    ("max", "MAXIMUM", 2, max, True, "the larger of a and b"),
    ("atan2", "ARCTAN2", 2, math.atan2, False, "the angle of (b, a) in radians"),
    ("log", "LOGARITHM", 2, sm.log, False, "logarithm of a in base b (default e); 0 where undefined"),
    ("abs", "ABSOLUTE", 1, abs, True, "absolute value"),
    ("sqrt", "SQRT", 1, sm.sqrt, False, "square root; 0 for negative numbers"),
    ("exp", "EXPONENT", 1, math.exp, False, "e to the power a"),
    ("sign", "SIGN", 1, sm.sign, False, "-1, 0 or 1"),
    ("floor", "FLOOR", 1, lambda a: float(math.floor(a)), False, "round down (stays a float)"),
    ("ceil", "CEIL", 1, lambda a: float(math.ceil(a)), False, "round up (stays a float)"),
    ("round", "ROUND", 1, sm.round_half_up, False, "round half up (stays a float)"),
    ("trunc", "TRUNC", 1, sm.trunc, False, "round toward zero (stays a float)"),
    ("fract", "FRACT", 1, sm.fract, False, "a - floor(a)"),
    ("sin", "SINE", 1, math.sin, False, "sine of radians"),
    ("cos", "COSINE", 1, math.cos, False, "cosine of radians"),
    ("tan", "TANGENT", 1, math.tan, False, "tangent of radians"),
    ("asin", "ARCSINE", 1, sm.asin, False, "arcsine in radians (input clamped to [-1, 1])"),
    ("acos", "ARCCOSINE", 1, sm.acos, False, "arccosine in radians (input clamped to [-1, 1])"),
    ("atan", "ARCTANGENT", 1, math.atan, False, "arctangent in radians"),
    ("radians", "RADIANS", 1, math.radians, False, "degrees to radians"),
    ("degrees", "DEGREES", 1, math.degrees, False, "radians to degrees"),
)


# What each operation's fold rules follow from (`Traits`); the others have none.
MATH_TRAITS: dict[str, Traits] = {
    "add": Traits(commutative=True, identity=("b", 0)),
    "subtract": Traits(identity=("b", 0)),
    "multiply": Traits(commutative=True, identity=("b", 1)),
    "divide": Traits(identity=("b", 1)),
    "power": Traits(identity=("b", 1), absorbs=("b", 0, 1.0)),
}


def _int_fold(name: str, fold: object) -> object:
    # On Int operands the int-closed operations must give ints (and mod must not go through floats).
    if name == "mod":
        return lambda a, b: sm.imod(a, b) if isinstance(a, int) and isinstance(b, int) else sm.fmod(a, b)
    return fold


def _math_node(name: str, op: str, arity: int, fold: object, int_closed: bool, doc: str) -> NodeDef:
    inputs = (_X, In("b", FLOAT, math.e, socket=1)) if name == "log" else (_X, _Y)[:arity]
    return NodeDef(
        f"math.{name}",
        "math",
        doc[0].upper() + doc[1:] + ".",
        inputs,
        FLOAT,
        "int when every operand is an int" if int_closed else "float",
        overload=name,
        fold=_int_fold(name, fold),  # type: ignore[arg-type]
        traits=(MATH_TRAITS[name],) if name in MATH_TRAITS else (),
        int_closed=int_closed,
        blender=Blender(
            "ShaderNodeMath",
            output=0,
            props=(("operation", op), ("use_clamp", False)),
            fixed=((2, 0.0),) if arity < 3 else (),
        ),
    )


_V, _W = In("a", VECTOR, socket=0), In("b", VECTOR, socket=1)

# (pcg name, Blender operation, inputs, result, fold, doc)
VECTOR_ROWS: tuple[tuple[str, str, tuple[In, ...], ScalarType, object, str], ...] = (
    ("add", "ADD", (_V, _W), VECTOR, lambda a, b: sm.vmap(lambda x, y: x + y, a, b), "`a + b` componentwise"),
    ("subtract", "SUBTRACT", (_V, _W), VECTOR, lambda a, b: sm.vmap(lambda x, y: x - y, a, b), "`a - b`"),
    ("multiply", "MULTIPLY", (_V, _W), VECTOR, lambda a, b: sm.vmap(lambda x, y: x * y, a, b), "`a * b`"),
    ("divide", "DIVIDE", (_V, _W), VECTOR, lambda a, b: sm.vmap(sm.divide, a, b), "`a / b`, 0 where b is 0"),
    ("scale", "SCALE", (_V, In("s", FLOAT, socket="Scale")), VECTOR, sm.scale, "`a * s` for a number s"),
    ("mod", "MODULO", (_V, _W), VECTOR, lambda a, b: sm.vmap(sm.fmod, a, b), "`a % b` componentwise"),
    ("min", "MINIMUM", (_V, _W), VECTOR, lambda a, b: sm.vmap(min, a, b), "componentwise minimum"),
    ("max", "MAXIMUM", (_V, _W), VECTOR, lambda a, b: sm.vmap(max, a, b), "componentwise maximum"),
    ("dot", "DOT_PRODUCT", (_V, _W), FLOAT, sm.dot, "dot product"),
    ("cross", "CROSS_PRODUCT", (_V, _W), VECTOR, sm.cross, "cross product"),
    ("distance", "DISTANCE", (_V, _W), FLOAT, sm.distance, "distance between two points"),
    ("length", "LENGTH", (_V,), FLOAT, sm.length, "length of a vector"),
    ("normalize", "NORMALIZE", (_V,), VECTOR, sm.normalize, "unit vector; (0, 0, 0) stays zero"),
    ("abs", "ABSOLUTE", (_V,), VECTOR, lambda a: sm.vmap(abs, a), "componentwise absolute value"),
    ("floor", "FLOOR", (_V,), VECTOR, lambda a: sm.vmap(lambda x: float(math.floor(x)), a), "componentwise"),
    ("ceil", "CEIL", (_V,), VECTOR, lambda a: sm.vmap(lambda x: float(math.ceil(x)), a), "componentwise"),
    ("fract", "FRACTION", (_V,), VECTOR, lambda a: sm.vmap(sm.fract, a), "componentwise a - floor(a)"),
    ("sin", "SINE", (_V,), VECTOR, lambda a: sm.vmap(math.sin, a), "componentwise sine of radians"),
    ("cos", "COSINE", (_V,), VECTOR, lambda a: sm.vmap(math.cos, a), "componentwise cosine of radians"),
    ("tan", "TANGENT", (_V,), VECTOR, lambda a: sm.vmap(math.tan, a), "componentwise tangent of radians"),
)


VECTOR_TRAITS: dict[str, Traits] = {
    "add": Traits(commutative=True, identity=("b", ZERO3)),
    "subtract": Traits(identity=("b", ZERO3)),
    "multiply": Traits(commutative=True, identity=("b", ONE3)),
    "scale": Traits(identity=("s", 1.0)),
}


def _vector_node(name: str, op: str, inputs: tuple[In, ...], result: ScalarType, fold: object, doc: str) -> NodeDef:
    return NodeDef(
        f"vector.{name}",
        "vector",
        doc[0].upper() + doc[1:] + ".",
        inputs,
        result,
        overload=name,
        fold=fold,  # type: ignore[arg-type]
        traits=(VECTOR_TRAITS[name],) if name in VECTOR_TRAITS else (),
        blender=Blender(
            "ShaderNodeVectorMath",
            output="Value" if result == FLOAT else "Vector",
            props=(("operation", op),),
        ),
    )


MATH_NODES = tuple(_math_node(*row) for row in MATH_ROWS)
VECTOR_NODES = tuple(_vector_node(*row) for row in VECTOR_ROWS)

# ── random values: Blender's Random Value node, bit for bit (proc3d/ir/blender_hash.py) ────────

# Blender declares Seed with the range [-10000, 10000]; a left-out ID is each element's index.
_SEED = In("seed", INT, 0, min=-10000, max=10000, socket="Seed", doc="another seed, other values")
_ID = In("id", INT, socket="ID", implicit="index", doc="what each value is for; each element's index by default")


def _lower_random_int(node: Build, ops: Sequence[Op], attrs: Mapping[str, AttrValue]) -> Op:
    # Blender 4.2's integer formula, floor(hash_to_float(id, seed) * (max + 1 - min) + min), from its
    # float Random Value (which hashes (seed, id): so the two are given swapped). 5.0's integer node
    # computes other numbers (min + hash % (max - min + 1), measured), so the node itself would make
    # a program differ between the two versions; built this way it is the same in both.
    low, high, seed, ident = ops
    unit = node("random_value", [_c(0.0), _c(1.0), ident, seed])
    span = node("math.add", [node("math.subtract", [high, low]), _c(1)])
    scaled = node("math.add", [node("math.multiply", [unit, span]), low])
    return node("int", [scaled], {"mode": "floor"})


_AXIS3 = Opt("axis", ("x", "y", "z"), "x", prop="axis", blender=("X", "Y", "Z"), doc="the local axis to align")


def _lower_align_rotation(node: Build, ops: Sequence[Op], attrs: Mapping[str, AttrValue]) -> Op:
    # Blender's node works in radians; PCG's rotations are degrees, so the result is turned back
    # (and the fold pass cancels the two scalings where it feeds a rotation input).
    vector, rotation, factor = ops
    aligned = node("rotation.align_euler", [rotation, factor, vector], {"axis": attrs["axis"]})
    return node("vector.scale", [aligned, _c(180.0 / math.pi)])


ROTATION_NODES: tuple[NodeDef, ...] = (
    NodeDef(
        "rotation.align_euler",
        "rotation",
        "Blender's Align Euler to Vector (pivot Auto), in radians: `align_rotation` is its PCG form.",
        (
            In("rotation", VECTOR, ZERO3, socket="Rotation"),
            In("factor", FLOAT, 1.0, min=0, max=1, socket="Factor"),
            In("vector", VECTOR, (0.0, 0.0, 1.0), socket="Vector"),
        ),
        VECTOR,
        options=(_AXIS3,),
        fold=lambda r, f, v, axis: sm.align_euler(r, f, v, axis),
        blender=Blender("FunctionNodeAlignEulerToVector", output="Rotation", props=(("pivot_axis", "AUTO"),)),
    ),
    NodeDef(
        "align_rotation",
        "rotation",
        "The rotation (Euler XYZ, degrees) that turns the local `axis` of `rotation` toward `vector`: "
        "copies that face outward, `instance(circle(), s, rotation=align_rotation(position))`.",
        (
            In("vector", VECTOR, doc="where the axis should point", field=True),
            In("rotation", VECTOR, ZERO3, angle=True, doc="degrees; the rotation to start from"),
            In("factor", FLOAT, 1.0, min=0, max=1, doc="how much of the way to turn"),
        ),
        VECTOR,
        options=(_AXIS3,),
        lowering=_lower_align_rotation,
    ),
)

RANDOM_NODES: tuple[NodeDef, ...] = (
    NodeDef(
        "random_value",
        "random",
        "A random float in [min, max] for each element (a field), the same on every run for one seed.",
        (In("min", FLOAT, 0.0, socket="Min_001"), In("max", FLOAT, 1.0, socket="Max_001"), _SEED, _ID),
        FLOAT,
        fold=lambda low, high, seed, ident: bh.random_float(low, high, ident, seed),
        blender=Blender("FunctionNodeRandomValue", output="Value_001", props=(("data_type", "FLOAT"),)),
    ),
    NodeDef(
        "random_value.vector",
        "random",
        "A random vector, each component in [min, max] of its axis, for each element.",
        (In("min", VECTOR, ZERO3, socket="Min"), In("max", VECTOR, ONE3, socket="Max"), _SEED, _ID),
        VECTOR,
        overload="random_value",
        fold=lambda low, high, seed, ident: bh.random_vector(low, high, ident, seed),
        blender=Blender("FunctionNodeRandomValue", output="Value", props=(("data_type", "FLOAT_VECTOR"),)),
    ),
    NodeDef(
        "random_bool",
        "random",
        "True with the given probability, for each element.",
        (In("probability", FLOAT, 0.5, min=0, max=1, socket="Probability"), _SEED, _ID),
        BOOL,
        fold=lambda p, seed, ident: bh.random_bool(p, ident, seed),
        blender=Blender("FunctionNodeRandomValue", output="Value_003", props=(("data_type", "BOOLEAN"),)),
    ),
    NodeDef(
        "random_int",
        "random",
        "A random int in [min, max] (both included) for each element: the same in Blender 4.2 and 5.0.",
        (In("min", INT, 0), In("max", INT, 100), _SEED, _ID),
        INT,
        lowering=_lower_random_int,
    ),
)

# ── field inputs: one value per element of the geometry the consuming node evaluates ─────────

# PCG names, not calls (`index * 10`); a program's own definition of the name shadows them.
FIELD_INPUT_NODES: tuple[NodeDef, ...] = (
    NodeDef(
        "index",
        "field input",
        "The index of each element (point, face, instance) in the domain the consuming node evaluates.",
        (),
        field_of(INT),
        blender=Blender("GeometryNodeInputIndex", output="Index"),
    ),
    NodeDef(
        "position",
        "field input",
        "The position of each point (of each face: its centre; of each instance: its origin).",
        (),
        field_of(VECTOR),
        blender=Blender("GeometryNodeInputPosition", output="Position"),
    ),
    NodeDef(
        "normal",
        "field input",
        "The unit normal of each face (of each point: the normalized mean of its faces' normals).",
        (),
        field_of(VECTOR),
        blender=Blender("GeometryNodeInputNormal", output="Normal"),
    ),
)


def _lower_rotation(node: Build, ops: Sequence[Op], attrs: Mapping[str, AttrValue]) -> Op:
    # The stored rotation is radians, as Blender's attribute; PCG's rotations are degrees (and the
    # fold pass cancels the two scalings where it feeds a rotation input).
    return node("vector.scale", [node("rotation.stored", []), _c(180.0 / math.pi)])


STORED_ROTATION = NodeDef(
    "rotation.stored",
    "rotation",
    "The rotation curve_to_points stored on each point (Euler XYZ, radians), 0 where there is none: "
    'Blender\'s Named Attribute "rotation".',
    (),
    field_of(VECTOR),
    # Its Name, "rotation", is set by blender_graph.GraphBuilder.node_rotation_stored.
    blender=Blender("GeometryNodeInputNamedAttribute", output="Attribute", props=(("data_type", "FLOAT_VECTOR"),)),
)
FIELD_INPUT_NODES += (
    NodeDef(
        "rotation",
        "field input",
        "The rotation (Euler XYZ, degrees) each point of `curve_to_points` keeps: +Z along the curve, +X along its "
        "normal; (0, 0, 0) on other points.",
        (),
        field_of(VECTOR),
        lowering=_lower_rotation,
    ),
)
FIELD_INPUTS: dict[str, NodeDef] = {n.name: n for n in FIELD_INPUT_NODES}

# ── the paper's transform shorthands ──────────────────────────────────────────────────────────

SUGAR: tuple[Sugar, ...] = (
    Sugar(
        "T",
        "`T(g, x, y, z)` translates: transform(g, translation=(x, y, z)).",
        (In("geometry", GEOMETRY), In("x", FLOAT, 0.0), In("y", FLOAT, 0.0), In("z", FLOAT, 0.0)),
        "transform",
        into="translation",
        verb="move",
    ),
    Sugar(
        "R",
        "`R(g, x, y, z)` rotates by Euler XYZ angles in degrees: transform(g, rotation=(x, y, z)).",
        (In("geometry", GEOMETRY), In("x", FLOAT, 0.0), In("y", FLOAT, 0.0), In("z", FLOAT, 0.0)),
        "transform",
        into="rotation",
        verb="rotate",
    ),
    Sugar(
        "S",
        "`S(g, s)` scales uniformly; `S(g, x, y, z)` per axis (a left-out axis keeps 1).",
        (In("geometry", GEOMETRY), In("x", FLOAT, 1.0), In("y", FLOAT, 1.0), In("z", FLOAT, 1.0)),
        "transform",
        into="scale",
        verb="scale",
        uniform=True,
    ),
)
SUGARS: dict[str, Sugar] = {s.name: s for s in SUGAR}

# ── named constants ───────────────────────────────────────────────────────────────────────────

# A program's own definition of one of these names shadows it, as Python's built-ins are shadowed,
# so no program that defined `pi` before it existed changes meaning.
CONSTANTS: dict[str, tuple[float, str]] = {
    "pi": (math.pi, "π, half a turn in radians (use degrees for angles PCG takes: 180)"),
    "tau": (math.tau, "τ = 2π, a full turn in radians"),
}

ALL: tuple[NodeDef, ...] = (
    GEOMETRY_NODES
    + FIELD_NODES
    + LOWERED_NODES
    + VALUE_NODES
    + MATH_NODES
    + VECTOR_NODES
    + ROTATION_NODES
    + RANDOM_NODES
    + FIELD_INPUT_NODES
    + (STORED_ROTATION,)
)
NODES: dict[str, NodeDef] = {n.name: n for n in ALL}
assert len(NODES) == len(ALL), "two nodes share a name"


def _surface() -> dict[str, tuple[NodeDef, ...]]:
    # A PCG function name -> the nodes it may mean, tried in order (float before vector).
    out: dict[str, list[NodeDef]] = {}
    for n in ALL:
        if n.name in FIELD_INPUTS:
            continue  # names, not calls (Scope.lookup)
        for name in (n.name, *([n.overload] if n.overload else []), *(a.name for a in n.aliases)):
            if "." not in name and n not in out.get(name, []):  # dotted IR names are not PCG syntax
                out.setdefault(name, []).append(n)
    return {k: tuple(v) for k, v in out.items()}


FUNCTIONS: dict[str, tuple[NodeDef, ...]] = _surface()


def resolve_alias(name: str, node: NodeDef) -> dict[str, str | bool]:
    """The options a PCG name presets on a node (`union` presets operation=union)."""
    for a in node.aliases:
        if a.name == name:
            return dict(a.preset)
    return {}


def accepts(node: NodeDef, types: Sequence[Type]) -> bool:
    """Do operand types (after implicit conversions) fit the node's inputs?"""
    types = [single(t) for t in types]  # a field fits wherever its single value does (misplaced_fields)
    if node.variadic:
        return all(assignable(t, node.inputs[0].type) for t in types)
    return len(types) == len(node.inputs) and all(
        assignable(t, i.type) or (i.type == VECTOR and t in (FLOAT, INT))
        for t, i in zip(types, node.inputs, strict=True)
    )
