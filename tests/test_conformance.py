"""The reference evaluator against real Blender (the bpy wheel), node by node and example by example.

One Blender process builds every graph (proc3d/blender_runner.py), evaluates it through a Geometry
Nodes modifier at each parameter setting, and saves the meshes; each test compares one of them
with the evaluator. Tolerances: positions within 1e-5 (Blender computes in float32), face counts
equal. Where the evaluator does not reproduce Blender's numbering (see ORDER_FREE), vertices are
compared as sorted sets and faces by their sizes.
"""

from __future__ import annotations

import json
import os

import pytest
from conftest import EXAMPLES, load_results, run_blender, settings_for
from meshcompare import assert_same

from proc3d.backends.blender_graph import blender_graph
from proc3d.diagnostics import Diagnostics, Source
from proc3d.driver import check_source
from proc3d.geometry.evaluate import evaluate
from proc3d.ir.core import Program, Value
from proc3d.ir.passes import specialize

NODE_CASES = [
    "cube()",
    "cube(size=(1, 2, 3), vertices_x=3, vertices_y=4, vertices_z=2)",
    "cube(size=2, vertices_x=3, vertices_y=3, vertices_z=3)",
    "cylinder()",
    "cylinder(radius=0.3, depth=1.5, vertices=7, side_segments=3, fill_segments=2)",
    'cylinder(vertices=5, fill="triangles", fill_segments=3)',
    'cylinder(vertices=6, fill="none", side_segments=2)',
    "cone()",
    "cone(radius_bottom=1, radius_top=0.4, depth=3, vertices=6, side_segments=2, fill_segments=2)",
    'cone(vertices=5, fill="triangles")',
    "cone(radius_bottom=0, radius_top=1, vertices=4)",
    "cylinder(radius=0, depth=1.5, vertices=16)",
    "cone(radius_bottom=0, radius_top=0, depth=2, vertices=8, side_segments=3)",
    "uv_sphere()",
    "uv_sphere(radius=2, segments=5, rings=3)",
    "grid()",
    "grid(size_x=2, size_y=3, vertices_x=4, vertices_y=5)",
    "circle(vertices=7)",
    'circle(vertices=6, fill="ngon")',
    'circle(vertices=5, radius=2, fill="triangles")',
    "line(count=5, start=(1, 2, 3), offset=(0.5, 0, 1))",
    "curve_to_mesh(rectangle(width=3, height=1))",
    "curve_to_mesh(curve_circle(radius=2, resolution=9))",
    "curve_to_mesh(curve_line(start=(1, 2, 3), end=(-1, 0, 2)))",
    "curve_to_mesh(arc())",
    "curve_to_mesh(arc(radius=2, start_angle=30, sweep_angle=-120, resolution=5))",
    "curve_to_mesh(arc(resolution=7, connect_center=true, invert=true))",
    "fill(arc(radius=0.5, sweep_angle=90, resolution=6, connect_center=true))",
    "fill(arc(sweep_angle=200, resolution=8)) |> extrude(0.2)",
    "fill(arc(sweep_angle=-200, resolution=8)) |> extrude(0.2)",
    "fill(arc(radius=0.6, sweep_angle=120, resolution=9, connect_center=true, invert=true)) |> extrude(0.1)",
    'fill(rectangle() |> S(-1, 1, 1), mode="triangles") |> extrude(0.3)',
    "instance(arc(radius=2, sweep_angle=120, resolution=4), cube(size=0.1))",
    "curve_to_mesh(arc(radius=0.5, start_angle=-45, sweep_angle=400, resolution=2), curve_circle(0.1, 5))",
    "cube() |> T(1, 2, 3) |> R(30, 45, 60) |> S(1, 2, 3)",
    "transform(uv_sphere(segments=6, rings=4), translation=(1, 0, 0), rotation=(10, 20, 30), scale=(2, 1, 0.5))",
    "join(cube(), uv_sphere(segments=4, rings=3), grid())",
    "switch(true, cube(), uv_sphere())",
    "switch(false, cube(), uv_sphere())",
    "instance(grid(vertices_x=3, vertices_y=2), cone(vertices=4), rotation=(0, 90, 45), scale=(1, 2, 0.5))",
    "join(instance(line(count=3), cube(size=0.2)), cube())",
    "instance(rectangle(), cylinder(vertices=5, radius=0.1))",
    "flip_faces(uv_sphere(segments=5, rings=4))",
    "curve_to_mesh(fillet(rectangle(width=2, height=1), radius=0.2, count=4))",
    "curve_to_mesh(fillet(rectangle(width=2, height=1), radius=0.9, count=3, limit_radius=true))",
    "curve_to_mesh(curve_circle(radius=2, resolution=12), curve_circle(radius=0.3, resolution=6))",
    "curve_to_mesh(curve_line(start=(0, 0, 0), end=(1, 0, 0)), curve_circle(radius=0.3, resolution=5), fill_caps=true)",
    "curve_to_mesh(curve_line(start=(0, 0, 0), end=(0, 0, 2)), rectangle(width=0.2, height=0.1))",
    # A path straight down: Blender's first normal is +X whichever way a tangent along Z points.
    "curve_to_mesh(curve_line(start=(0, 0, 2), end=(0, 0, 0)), rectangle(width=0.2, height=0.1))",
    "fill(rectangle(width=2, height=1))",
    "fill(fillet(rectangle(width=2, height=1), radius=0.3, count=5))",
    "fill(rectangle()) |> extrude(0.5)",
    "grid(vertices_x=3, vertices_y=3) |> extrude(-0.2)",
    # A region's vertex moves by the mean of its faces' normals, neither angle-weighted nor unit:
    # a cube's corner by h·(1, 1, 1)/3 (a bent grid's crease: in FIELD_CASES).
    "cube() |> extrude(0.3)",
    "torus()",
    "torus(2, 0.5, 12, 6)",
    'mirror(cube() |> T(1, 0, 0), axis="x")',
    'mirror(cone(vertices=5) |> T(0, 0, 1), axis="z")',
    "array(cube(size=0.5), 4, (1, 0.5, 0))",
    "ico_sphere()",
    "ico_sphere(radius=2, subdivisions=3)",
    'fill(fillet(rectangle(width=2, height=1), radius=0.3, count=3), mode="triangles")',
    "difference(cube(), uv_sphere(radius=0.6))",
    "union(cube(), cube() |> T(0.5, 0.5, 0.5))",
    "intersect(cylinder(vertices=16), cube(size=1.5))",
    # Blender's own lower bounds (measured): one vertex along an axis flattens a cube or a grid,
    # and a fill of an outline without area is its distinct points and edges.
    "cube(size=(1, 2, 3), vertices_x=1, vertices_y=3, vertices_z=2)",
    "cube(size=(1, 2, 3), vertices_x=1, vertices_y=1, vertices_z=4)",
    "grid(size_x=2, size_y=3, vertices_x=1, vertices_y=4)",
    "fill(rectangle(width=2, height=0))",
    # Issue 16, meshes. Merge by Distance, mode All: coincident faces, averaged positions, faces
    # that collapse, and inside instances.
    "merge_by_distance(join(cube(), cube() |> T(1, 0, 0)))",
    "merge_by_distance(join(grid(vertices_x=2, vertices_y=2),"
    " grid(vertices_x=2, vertices_y=2) |> T(0.0005, 0.0003, 0)))",
    "merge_by_distance(cube(size=(1, 0.0005, 1)))",
    "merge_by_distance(join(uv_sphere(segments=6, rings=4), uv_sphere(segments=6, rings=4)), distance=0.01)",
    "merge_by_distance(instance(line(count=2, offset=(3, 0, 0)), join(cube(), cube() |> T(1, 0, 0))))",
    "merge_by_distance(join(fill(rectangle()) |> extrude(0.5), fill(rectangle()) |> flip_faces), distance=0)",
    # Subdivide Mesh: quads, n-gons, loose edges, several levels, level 0.
    "subdivide_mesh(cube())",
    "subdivide_mesh(cube(), 3)",
    'subdivide_mesh(join(line(count=3), circle(vertices=3, fill="ngon")))',
    "subdivide_mesh(cylinder(vertices=5), 2)",
    "subdivide_mesh(cube(size=(1, 2, 3)), 0)",
    # Convex Hull: n-gon faces where the hull is flat, of meshes, curves and instances.
    "convex_hull(cube())",
    "convex_hull(cylinder(vertices=6))",
    "convex_hull(join(cube(size=0.2) |> T(1, 0, 0), cube(size=0.3) |> T(-1, 0, 0),"
    " cylinder(radius=0.2, depth=0.6, vertices=8) |> T(0, 1, 0)))",
    "convex_hull(instance(curve_circle(radius=0.5, resolution=6), cube(size=0.1)) |> realize)",
    "convex_hull(join(cube(), instance(line(count=2, offset=(3, 0, 0)), cube(size=0.1))))",
    "convex_hull(ico_sphere(subdivisions=2))",
    "convex_hull(join(curve_circle(resolution=7), curve_circle(radius=0.5, resolution=5) |> T(0, 0, 1)))",
    # Mesh to Curve: open chains, loops, a cube's edges (swept, so cyclic and order both show).
    "curve_to_mesh(mesh_to_curve(cube()), curve_circle(0.01, 3))",
    "curve_to_mesh(mesh_to_curve(join(line(count=3), circle(vertices=4) |> T(5, 0, 0))))",
    "curve_to_mesh(mesh_to_curve(circle(vertices=5)), curve_circle(0.1, 4))",
    "curve_to_mesh(mesh_to_curve(curve_to_mesh(arc(resolution=5))), curve_circle(0.1, 4))",
    # The prism: the extrusion welded to its flipped fill.
    "prism(rectangle(2, 1), 0.5)",
    "prism(curve_circle(1, 12), -0.5)",
    "prism(arc(sweep_angle=-200, resolution=8), 0.2)",
    "prism(fillet(rectangle(width=2, height=1), radius=0.3, count=3))",
    # Curves of issue 16 (also run against bpy 4.2.0 when they came).
    "curve_to_mesh(spiral())",
    "curve_to_mesh(spiral(resolution=7, rotations=1.3, start_radius=0.5, end_radius=0.5, height=-1, reverse=true))",
    "curve_to_mesh(spiral(resolution=12, rotations=0.25, start_radius=2, end_radius=0))",
    "curve_to_mesh(spiral(resolution=10, rotations=3, start_radius=1, end_radius=1, height=3), curve_circle(0.1, 6))",
    "curve_to_mesh(star())",
    "curve_to_mesh(star(points=5, inner_radius=0.4, outer_radius=1, twist=20))",
    "fill(star(points=6, inner_radius=2.5, outer_radius=1, twist=-15))",
    "fill(star(points=5, inner_radius=0.5, outer_radius=1.2)) |> extrude(0.3)",
    "instance(star(points=3), cube(size=0.1))",
    "curve_to_mesh(quadratic_bezier())",
    "curve_to_mesh(quadratic_bezier(resolution=5, start=(0, 0, 0), middle=(1, 2, 3), end=(-1, 0, 2)))",
    "curve_to_mesh(quadratic_bezier(8, (0, 0, 0), (0, 1, 1), (0, 0, 2)), star(4, 0.05, 0.1))",
    "fill(join(quadratic_bezier(6, (0, -0.5, 0), (0.6, 0, 0), (0, 0.5, 0)), trim_curve(star(), 0.1, 0.6) |> T(3, 0, 0)))",  # noqa: E501
    "curve_to_mesh(resample_curve(star()))",
    "curve_to_mesh(resample_curve(quadratic_bezier(resolution=4), count=7))",
    "curve_to_mesh(resample_curve(join(rectangle(3, 1), curve_line((0, 0, 0), (1, 1, 1))), count=5))",
    "curve_to_mesh(resample_curve(spiral(resolution=5, rotations=1), count=2), curve_circle(0.1, 4))",
    "curve_to_mesh(trim_curve(quadratic_bezier(resolution=6), start=0.2, end=0.7))",
    "curve_to_mesh(trim_curve(curve_circle(radius=1, resolution=10), start=0.13, end=0.81))",
    "curve_to_mesh(trim_curve(curve_circle(radius=1, resolution=10), start=0.83, end=0.21))",
    "curve_to_mesh(trim_curve(rectangle(width=2, height=2), start=0.25, end=0.75))",
    "curve_to_mesh(trim_curve(rectangle(width=2, height=1), start=0.1))",
    "curve_to_mesh(trim_curve(star(points=4), end=0.6), curve_circle(0.05, 4))",
    "curve_to_mesh(trim_curve(arc(resolution=9), start=0.7, end=0.3))",
    "curve_to_mesh(trim_curve(spiral(resolution=6, rotations=1, height=0), 0.3, 0.3), curve_circle(0.1, 4))",
]

# Inputs driven outside their range by a parameter (issue 13): the node must do what Blender does,
# per input (proc3d.ir.ranges; measured on 4.2 and 5.0): make nothing, clamp, pass its geometry
# through, or compute with the raw value. Each program is evaluated at each setting, here and in bpy.
RANGE_CASES: list[tuple[str, list[dict[str, Value]]]] = [
    ("in n = 2 [-2, 2000]\nout cube(vertices_x=n)", [{"n": 1}, {"n": 0}, {"n": -1}, {"n": 1200}]),
    (
        "in a = 2 [-2, 5]\nin b = 2 [-2, 5]\nout cube(size=(1, 2, 3), vertices_x=a, vertices_y=b, vertices_z=3)",
        [{"a": 1}, {"b": 1}, {"a": 1, "b": 1}, {"a": 0}],
    ),
    (
        "in a = 2 [-2, 5]\nin b = 2 [-2, 5]\nout cube(size=(1, 2, 3), vertices_x=3, vertices_y=a, vertices_z=b)",
        [{"b": 1}, {"a": 1, "b": 1}],
    ),
    ("in s = 1.0 [-2, 2]\nout cube(size=(s, 1, 2))", [{"s": -0.5}]),
    # Above its max a count is used as it is; not compared at 4,500 vertices, where Blender's float32
    # angle accumulation drifts 2e-4 from the evaluator's float64 rings (1e-6 at 48 vertices).
    ("in n = 8 [-2, 5000]\nout cylinder(vertices=n)", [{"n": 2}, {"n": 0}]),
    ("in n = 1 [-2, 4]\nout cylinder(vertices=6, side_segments=n)", [{"n": 0}]),
    ("in n = 1 [-2, 4]\nout cylinder(vertices=6, fill_segments=n)", [{"n": 0}]),
    ('in n = 1 [-2, 4]\nout cylinder(vertices=6, fill_segments=n, fill="none")', [{"n": 0}, {"n": -1}]),
    ("in r = 1.0 [-2, 2]\nout cylinder(radius=r, depth=r, vertices=7)", [{"r": -0.5}]),
    ("in r = 0.5 [-2, 2]\nout cone(radius_bottom=1, radius_top=r, vertices=6)", [{"r": -0.5}]),
    ("in r = 0.5 [-2, 2]\nout cone(radius_bottom=r, radius_top=0.2, vertices=6, side_segments=2)", [{"r": -0.5}]),
    ("in n = 3 [-2, 8]\nout cone(vertices=n)", [{"n": 2}]),
    (
        "in s = 8 [-2, 20]\nin r = 4 [-2, 20]\nout uv_sphere(segments=s, rings=r)",
        [{"s": 2}, {"r": 1}, {"r": 2}, {"s": 3, "r": 2}],
    ),
    (
        "in r = 1.0 [-2, 2]\nin k = 2 [-2, 12]\nout ico_sphere(radius=r, subdivisions=k)",
        [{"r": -0.5}, {"k": 0}, {"k": -1}, {"k": 4}],  # k = 8 (raw above max 7): see test_evaluate
    ),
    (
        "in a = 3 [-2, 20]\nin b = 3 [-2, 20]\nout grid(size_x=2, size_y=3, vertices_x=a, vertices_y=b)",
        [{"a": 1}, {"b": 1}, {"a": 1, "b": 1}, {"a": 0}],
    ),
    ("in s = 1.0 [-2, 2]\nout grid(size_x=s, vertices_x=4)", [{"s": -0.5}]),
    ("in n = 8 [-2, 20]\nout circle(vertices=n)", [{"n": 2}, {"n": 0}]),
    ('in r = 1.0 [-2, 2]\nout circle(radius=r, vertices=5, fill="ngon")', [{"r": -0.5}]),
    ("in n = 3 [-2, 20]\nout line(count=n, offset=(1, 0, 0))", [{"n": 0}, {"n": -1}]),
    ("in w = 1.0 [-2, 2]\nout curve_to_mesh(rectangle(width=w, height=1))", [{"w": -0.5}]),
    ("in w = 1.0 [-2, 2]\nout fill(rectangle(width=2, height=w))", [{"w": -0.5}]),
    ("in n = 8 [-2, 20]\nout curve_to_mesh(curve_circle(resolution=n))", [{"n": 2}, {"n": 0}, {"n": -1}]),
    ("in r = 1.0 [-2, 2]\nout curve_to_mesh(curve_circle(radius=r, resolution=6))", [{"r": -0.5}]),
    ("in n = 8 [-2, 20]\nout curve_to_mesh(arc(resolution=n))", [{"n": 2}, {"n": 1}, {"n": -1}]),
    ("in a = 90.0 [-400, 400]\nout curve_to_mesh(arc(sweep_angle=a, resolution=6))", [{"a": -400.0}]),
    (
        "in c = 2 [-2, 8]\nin r = 0.3 [-1, 1]\n"
        "out curve_to_mesh(fillet(rectangle(width=2, height=1), radius=r, count=c))",
        [{"c": 0}, {"c": -1}, {"r": -0.5}, {"r": -0.5, "c": 3}],
    ),
    ("in r = 0.25 [-1, 1]\nin n = 12 [-2, 20]\nout torus(1, r, 8, n)", [{"r": -0.25}, {"n": 2}]),
    ("in n = 8 [-2, 20]\nout torus(1, 0.25, n, 6)", [{"n": 2}, {"n": 0}]),
    ("in n = 3 [-2, 8]\nout array(cube(size=0.5), n, (1, 0, 0))", [{"n": 0}, {"n": -1}]),
    ("in h = 0.5 [-1, 1]\nout fill(rectangle()) |> extrude(h)", [{"h": 0.0}, {"h": -0.5}]),
    ("in n = 1 [-2, 8]\nout subdivide_mesh(fill(rectangle()), n)", [{"n": -1}, {"n": 7}]),
    ("in d = 0.001 [-1, 1]\nout merge_by_distance(join(cube(), cube() |> T(1.0005, 0, 0)), d)", [{"d": -0.5}]),
    ("in h = 0.5 [-1, 1]\nout prism(rectangle(), h)", [{"h": -0.5}, {"h": 0.25}]),
    ("in n = 8 [-2, 20]\nout curve_to_mesh(spiral(resolution=n, rotations=1))", [{"n": 0}, {"n": -1}]),
    ("in r = 1.0 [-2, 2]\nout curve_to_mesh(spiral(resolution=6, rotations=r))", [{"r": 0.0}, {"r": -0.5}, {"r": 0.1}]),
    (
        "in n = 5 [-2, 20]\nin a = 1.0 [-2, 3]\nin b = 2.0 [-2, 3]\nout curve_to_mesh(star(n, a, b))",
        [{"n": 2}, {"n": -1}, {"a": -0.5}, {"b": -1.0}],
    ),
    ("in n = 4 [-2, 20]\nout curve_to_mesh(quadratic_bezier(resolution=n))", [{"n": 2}, {"n": 0}]),
    ("in n = 4 [-2, 20]\nout curve_to_mesh(resample_curve(star(), count=n))", [{"n": 1}, {"n": 0}, {"n": -2}]),
    (
        "in s = 0.0 [-1, 2]\nin e = 1.0 [-1, 2]\nout curve_to_mesh(trim_curve(quadratic_bezier(resolution=5), s, e))",
        [{"s": -0.5}, {"e": 1.5}, {"s": 0.6, "e": 0.4}, {"s": 1.5, "e": 1.7}, {"s": -0.5, "e": -0.2}],
    ),
    (
        "in s = 0.0 [-1, 2]\nin e = 1.0 [-1, 2]\nout curve_to_mesh(trim_curve(curve_circle(resolution=8), s, e))",
        [{"s": -0.5}, {"e": 1.5}, {"s": 0.55, "e": 0.4}, {"s": 0.3, "e": 0.3}, {"s": 0.4, "e": -0.5}],
    ),
]


# Fields (issue 16): evaluated per element by the consuming node, compared with Blender 5.0 here and
# with Blender 4.2 in test_fields_match_blender_4_2 (same tolerances).
FIELD_CASES = [
    # Curve radii: Curve to Mesh scales the profile by them (4.2 natively, 5.0 through its Scale),
    # and resample, trim and fillet carry them as Blender carries point attributes.
    "curve_to_mesh(set_curve_radius(resample_curve(quadratic_bezier(start=(0, 0, 0), middle=(0.3, 0, 0.8),"
    " end=(0, 0, 1.4)), 12), radius=1 - index / 14), curve_circle(radius=0.03, resolution=8), fill_caps=true)",
    "curve_to_mesh(trim_curve(set_curve_radius(resample_curve(curve_line(end=(0, 0, 2)), 5), selection=index > 1,"
    " radius=2) |> T(1, 0, 0) |> S(2, 2, 2), 0.1, 0.9), curve_circle(radius=0.1, resolution=6))",
    "curve_to_mesh(join(set_curve_radius(curve_line(), radius=0.5), curve_line(start=(0, 1, 0), end=(1, 1, 0))),"
    " curve_circle(radius=0.2, resolution=4))",
    "curve_to_mesh(fillet(set_curve_radius(rectangle(), radius=index * 0.5 + 0.5), radius=0.2, count=3),"
    " curve_circle(radius=0.05, resolution=4))",
    "curve_to_mesh(resample_curve(set_curve_radius(curve_circle(resolution=4), radius=index + 1), 9),"
    " curve_circle(radius=0.1, resolution=4))",
    # A region extruded across a crease: the crease moves by the mean of its faces' normals.
    "set_position(grid(vertices_x=5, vertices_y=3), selection=position.x > 0.4, offset=(0, 0, 0.3)) |> extrude(0.1)",
    "instance(line(count=6, offset=(0, 0, 0.2)), cube(size=(1, 0.2, 0.05)), rotation=(0, 0, index * 25))",
    "instance(grid(vertices_x=3, vertices_y=4), cone(vertices=4), scale=(1, 1, 1 + index * 0.5),"
    " rotation=(index * 10, 0, 45))",
    "instance(grid(vertices_x=4, vertices_y=3), cube(size=0.2), selection=index % 3 != 1)",
    "instance(grid(vertices_x=4, vertices_y=4), cube(size=0.1), selection=position.x > 0, scale=position.y + 1)",
    "instance(curve_circle(radius=2, resolution=8), cube(size=0.3), rotation=(0, 0, index * 45), scale=(2, 0.5, 1))",
    "instance(join(line(count=3), rectangle()), cube(size=0.1), rotation=(0, 0, index * 30))",
    "instance(cylinder(vertices=6, side_segments=2), cube(size=0.1), scale=normal.x + 1.5)",
    "instance(line(count=5), cube(size=0.2), scale=switch(index > 2, 2.0, 0.5))",
    "instance(line(count=5), cube(size=0.2), rotation=(0, 0, sin(index) * 90), scale=max(index * 0.3, 0.4))",
    # Random values: Blender's hash, bit for bit (tests/test_blender_hash.py); random_int is built
    # from the float node so that 4.2 and 5.0 agree.
    "instance(line(count=20, offset=(0.1, 0, 0)), cube(size=0.05), scale=(1, 1, random_value(0.5, 3, seed=7)))",
    "instance(grid(vertices_x=5, vertices_y=5), cube(size=0.1), rotation=random_value((-30, -30, 0), (30, 30, 90),"
    " seed=-3), selection=random_bool(0.6, seed=11))",
    "instance(line(count=30, offset=(0.1, 0, 0)), cube(size=0.05), scale=(1, 1, random_int(1, 4, seed=5)))",
    "instance(line(count=8, offset=(0.1, 0, 0)), cube(size=0.05), scale=random_value(0.5, 2, seed=index * 3, id=2))",
    "set_position(grid(vertices_x=4, vertices_y=3), offset=(0, 0, position.x * position.y))",
    "set_position(cube(), selection=position.z > 0, position=position * 1.5)",
    "curve_to_mesh(set_position(curve_circle(resolution=8), offset=(0, 0, index * 0.1)))",
    "set_position(instance(line(count=3), cube(size=0.2)), offset=(index * 0.3, 0, 0))",
    "translate_instances(instance(line(count=4), cube(size=0.2), rotation=(0, 0, 45)),"
    " translation=(index * 0.1, 0, 0))",
    "translate_instances(instance(line(count=4), cube(size=0.2), scale=2), translation=(0.1, 0, 0),"
    " local_space=false, selection=index > 1)",
    "rotate_instances(instance(line(count=4), cube(size=(0.4, 0.1, 0.1))), rotation=(0, 0, index * 20),"
    " pivot=(0.2, 0, 0))",
    "rotate_instances(instance(line(count=3), cube(size=(0.4, 0.1, 0.1)), rotation=(0, 30, 0)), rotation=(0, 0, 45),"
    " local_space=false)",
    # Rotation in local space about the instance's own axes: a non-uniform scale stays along them.
    "rotate_instances(instance(line(count=3), cube(size=0.2), rotation=(0, 30, 0), scale=(1, 3, 1)),"
    " rotation=(20, 0, index * 30), pivot=(0.1, 0, 0))",
    "scale_instances(instance(line(count=4), cube(size=0.2), rotation=(0, 0, 30)), scale=(1, 1, index + 1),"
    " center=(0, 0, -0.1))",
    "scale_instances(instance(line(count=3), cube(size=0.2), rotation=(0, 0, 30)), scale=(2, 1, 1), local_space=false)",
    "array(cube(size=(1, 0.2, 0.05)) |> T(0.6, 0, 0), 6, (0, 0, 0.1), rotation=(0, 0, 30), scale=(0.95, 1, 1.1))",
    "instance(circle(radius=1, vertices=8), cube(size=(0.4, 0.05, 0.1)), rotation=align_rotation(position))",
    "instance(circle(radius=1, vertices=6), cube(size=(0.1, 0.05, 0.4)), rotation=align_rotation(position + (0, 0, 1),"
    ' axis="z", factor=0.5, rotation=(0, 0, 30)))',
    "instance(grid(vertices_x=3, vertices_y=3), cone(vertices=5),"
    ' rotation=align_rotation((position.x, 1, 0.5), axis="y"))',
    "delete(grid(vertices_x=3, vertices_y=3), selection=index == 4)",
    "delete(grid(vertices_x=3, vertices_y=3), selection=index == 0)",
    "delete(grid(vertices_x=5, vertices_y=4), selection=position.x > 0.1)",
    'delete(grid(vertices_x=4, vertices_y=4), selection=index % 2 == 0, domain="face")',
    'delete(cube(), selection=normal.z > 0.5, domain="face")',
    'delete(uv_sphere(segments=8, rings=4), selection=position.z < 0, domain="face")',
    "curve_to_mesh(delete(join(curve_circle(resolution=6), rectangle() |> T(3, 0, 0)), selection=index == 1,"
    ' domain="spline"))',
    "curve_to_mesh(delete(curve_circle(resolution=8), selection=index % 3 == 0))",
    'delete(instance(line(count=5), cube(size=0.2)), selection=index == 1 or index == 3, domain="instance")',
    # Curve to Points: the points, and the rotation they keep (+Z along the curve, +X along its
    # normal) read after a transform, a join with points that have none (0) and a set_position.
    "instance(curve_to_points(quadratic_bezier(6, middle=(0.5, 2, 1)), 7), cube(size=(0.3, 0.1, 0.05)),"
    " rotation=rotation)",
    "instance(curve_to_points(curve_circle(radius=1.5, resolution=8), 12), cone(vertices=4), rotation=rotation)",
    "set_position(curve_to_points(spiral(8, 1.5, 1, 0.5, 1), 9), offset=rotation * 0.1)",
    "instance(join(curve_to_points(star(5), 10) |> T(0, 0, 1), line(count=3)), cube(size=0.1),"
    " rotation=rotation + (0, 0, 10))",
    "instance(curve_to_points(join(curve_line(end=(0, 1, 1)), rectangle() |> T(2, 0, 0)), 5), cube(size=0.1),"
    " rotation=rotation, scale=(1, 2, 0.5))",
]


def _cases() -> list[tuple[str, Program, list[dict[str, Value]]]]:
    cases = []
    for i, expr in enumerate(FIELD_CASES):
        cases.append((f"field{i}: {expr}", check_source(Source(f"out {expr}\n", f"field{i}.pcg")), [{}]))
    for i, expr in enumerate(NODE_CASES):
        cases.append((f"node{i}: {expr}", check_source(Source(f"out {expr}\n", f"node{i}.pcg")), [{}]))
    for i, (text, settings) in enumerate(RANGE_CASES):
        name = f"range{i}: {text.splitlines()[-1][4:]}"
        cases.append((name, check_source(Source(text + "\n", f"range{i}.pcg")), settings))
    for path in EXAMPLES:
        prog = check_source(Source(path.read_text(), str(path)))
        cases.append((path.stem, prog, settings_for(prog)))
    return cases


CASES = _cases()
# tools/blender_env.sh builds the Blender that BPY_VERSION names (5.0.1 unless set).
BLENDER_42 = os.environ.get("BPY_VERSION", "").startswith("4.")


@pytest.fixture(scope="session")
def blender_meshes(tmp_path_factory: pytest.TempPathFactory, blender_python: str) -> dict[tuple[int, int], object]:
    tmp = tmp_path_factory.mktemp("blender")
    jobs = [{"graph": blender_graph(prog), "settings": settings} for _, prog, settings in CASES]
    (tmp / "jobs.json").write_text(json.dumps(jobs))
    run_blender(blender_python, [str(tmp / "jobs.json"), str(tmp / "out")])
    return load_results(tmp / "out", [len(s) for _, _, s in CASES])


@pytest.mark.parametrize("index", range(len(CASES)), ids=[c[0] for c in CASES])
def test_matches_blender(index: int, blender_meshes: dict[tuple[int, int], object]):
    name, prog, settings = CASES[index]
    for j, setting in enumerate(settings):
        theirs = blender_meshes[(index, j)]
        assert not isinstance(theirs, str), f"Blender failed on {name}:\n{theirs}"
        assert isinstance(theirs, dict)
        d = Diagnostics()
        values = specialize.check_values(prog, setting, d)
        assert not d.items
        ours = evaluate(prog, values)
        assert_same(prog, ours, theirs, f"{name} at {setting or 'defaults'}", BLENDER_42)


FIELD_INDICES = [i for i, c in enumerate(CASES) if c[0].startswith("field")]


@pytest.fixture(scope="session")
def blender42_fields(tmp_path_factory: pytest.TempPathFactory, infinigen_python: str) -> dict[tuple[int, int], object]:
    # Blender 4.2 (the bpy of the Infinigen environment), for the field cases only: they are the ones
    # whose sockets (Rotation, diamond field sockets) changed between 4.2 and 5.0.
    tmp = tmp_path_factory.mktemp("blender42")
    jobs = [{"graph": blender_graph(CASES[i][1]), "settings": CASES[i][2]} for i in FIELD_INDICES]
    (tmp / "jobs.json").write_text(json.dumps(jobs))
    run_blender(infinigen_python, [str(tmp / "jobs.json"), str(tmp / "out")])
    got = load_results(tmp / "out", [len(CASES[i][2]) for i in FIELD_INDICES])
    return {(FIELD_INDICES[k], j): v for (k, j), v in got.items()}


@pytest.mark.parametrize("index", FIELD_INDICES, ids=[CASES[i][0] for i in FIELD_INDICES])
def test_fields_match_blender_4_2(index: int, blender42_fields: dict[tuple[int, int], object]):
    name, prog, settings = CASES[index]
    for j, setting in enumerate(settings):
        theirs = blender42_fields[(index, j)]
        assert not isinstance(theirs, str), f"Blender 4.2 failed on {name}:\n{theirs}"
        assert isinstance(theirs, dict)
        d = Diagnostics()
        values = specialize.check_values(prog, setting, d)
        ours = evaluate(prog, values)
        assert_same(prog, ours, theirs, f"{name} at {setting or 'defaults'} (Blender 4.2)", blender42=True)
