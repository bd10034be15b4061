"""Target openscad: rendered by Debian's real `openscad` binary (2021.01) and compared with the
reference evaluator, at the defaults, with -D overrides and through -p/-P parameter sets.

Tolerances (the issue's): bounds within 1e-4; volume within 1e-3 relative; symmetric Chamfer
distance at most 1e-3 of the bounding diagonal. OpenSCAD writes STL with 6 significant digits,
and computes in doubles where Blender uses float32: both far inside those.

The reference solid is the union of the evaluator's closed pieces, as OpenSCAD's implicit union
of a join makes it, with the open base that Blender's extrude leaves closed (see meshcompare).
"""

from __future__ import annotations

import json
import os
import pathlib
import re
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from conftest import EXAMPLES, ROOT, settings_for
from meshcompare import solid, surface_gaps

from proc3d.diagnostics import PCGError, Source
from proc3d.driver import check_source, compile_program
from proc3d.geometry.evaluate import evaluate
from proc3d.ir.core import Value

# The lamp's shade is a sheet (a cone without caps): OpenSCAD models solids, so it is refused. The
# mug's handle is a tube swept along an arc, and OpenSCAD's sweeps are straight lines and circles.
# The lantern's cage is swept along a mesh's edges (mesh_to_curve), which OpenSCAD has no curve for.
# The fence's ground and the ottoman's cushion are moved vertex by vertex (set_position), which a
# solid modeller has no form for (their copies, which vary per element, OpenSCAD writes).
# The chain turns each link by the rotation curve_to_points keeps, which OpenSCAD's points lack.
REFUSED = {"lamp", "mug", "lantern", "fence", "ottoman", "chain"}
SOLIDS = [p for p in EXAMPLES if p.stem not in REFUSED]


def openscad() -> str:
    found = shutil.which("openscad")
    if found is None:
        if os.environ.get("CI") == "true":
            pytest.fail("openscad is missing (make test installs it with tools/openscad_env.sh)")
        pytest.skip("openscad is not installed (tools/openscad_env.sh)")
    return found


def scad_literal(v: Value) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, tuple):
        return "[" + ", ".join(repr(float(c)) for c in v) + "]"
    return repr(v)


def render(scad: pathlib.Path, *args: str) -> tuple[np.ndarray, np.ndarray, str]:
    """OpenSCAD's mesh of a file (vertices, triangles) and what it printed."""
    import trimesh

    out = scad.with_suffix(f".{abs(hash(args))}.stl")
    done = subprocess.run([openscad(), "-o", str(out), *args, str(scad)], capture_output=True, text=True, timeout=600)
    if "Current top level object is empty" in done.stderr:  # OpenSCAD exports no file for nothing
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), done.stderr
    assert done.returncode == 0, done.stderr[-2000:]
    assert "ERROR" not in done.stderr, done.stderr[-2000:]
    m = trimesh.load(str(out), force="mesh")
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64), done.stderr


def render_set(scad: pathlib.Path, sets: pathlib.Path, name: str) -> tuple[np.ndarray, np.ndarray, str]:
    # OpenSCAD 2021 silently renders the defaults for a set name it does not find: refuse that here.
    known = json.loads(sets.read_text())["parameterSets"]
    if name not in known:
        raise KeyError(f"parameter set {name!r} is not in {sets.name}: OpenSCAD would use the defaults")
    return render(scad, "-p", str(sets), "-P", name)


def reference(path: pathlib.Path, values: dict[str, Value]) -> tuple[np.ndarray, np.ndarray]:
    return solid(evaluate(check_source(Source(path.read_text(), path.name)), values))


def assert_same_solid(ours: tuple[np.ndarray, np.ndarray], scad: tuple[np.ndarray, np.ndarray], where: str) -> None:
    gaps, _ = surface_gaps(ours, scad)
    assert gaps == [], where


def emit(path: pathlib.Path, tmp: pathlib.Path, values: dict[str, Value] | None = None) -> pathlib.Path:
    _, text = compile_program(Source(path.read_text(), path.name), "openscad", values)
    scad = tmp / f"{path.stem}.scad"
    scad.write_text(str(text))
    return scad


@pytest.mark.parametrize("path", SOLIDS, ids=[p.stem for p in SOLIDS])
def test_round_trip_at_defaults_and_with_overrides(tmp_path, path):
    """One emitted file, rendered at its defaults and with -D overrides for the other two settings."""
    scad = emit(path, tmp_path)
    program = check_source(Source(path.read_text(), path.name))
    settings = settings_for(program)

    def one(values: dict[str, Value]) -> tuple[np.ndarray, np.ndarray, str]:
        defines = [a for k, v in values.items() for a in ("-D", f"{k}={scad_literal(v)}")]
        return render(scad, *defines)

    with ThreadPoolExecutor(2) as pool:  # two cores; CGAL runs single-threaded
        rendered = list(pool.map(one, settings))
    for values, (ov, ot, log) in zip(settings, rendered, strict=True):
        assert "WARNING: Ignoring unknown" not in log and "undefined operation" not in log, log
        assert_same_solid(reference(path, values), (ov, ot), f"{path.stem} {values}")


def test_parameter_sets_and_an_unknown_set_name(tmp_path):
    path = ROOT / "examples" / "table.pcg"
    scad = emit(path, tmp_path)
    program = check_source(Source(path.read_text(), path.name))
    high = settings_for(program)[1]
    sets = tmp_path / "table.json"
    strings = {k: scad_literal(v) for k, v in high.items()}  # the Customizer's file holds strings
    sets.write_text(json.dumps({"parameterSets": {"wide": strings}, "fileFormatVersion": "1"}))
    ov, ot, _ = render_set(scad, sets, "wide")
    assert_same_solid(reference(path, high), (ov, ot), "set wide")
    # The set really applied: the defaults give another shape (a silent fallback would match them).
    dv, _, _ = render(scad)
    assert not np.allclose(dv.max(0), ov.max(0), atol=1e-3)
    with pytest.raises(KeyError, match="would use the defaults"):
        render_set(scad, sets, "wdie")


def test_customizer_section(tmp_path):
    text = emit(ROOT / "examples" / "table.pcg", tmp_path).read_text()
    head = text[: text.index("{")]  # OpenSCAD 2021 reads parameters only before the first brace
    assert "/* [Top] */" in head and "/* [Legs] */" in head and "/* [Hidden] */" in head
    customizer = head[: head.index("/* [Hidden] */")]
    assert re.search(
        r"^// Corner radius: Fillet radius of the table top corners\ntop_curve = 0\.1; // \[0\.01:0\.001:0\.4\]$",
        customizer,
        re.M,
    )
    assert re.search(r"^// Legs: Show the legs\nlegs_on = true;$", customizer, re.M)
    # Every line of the Customizer section is a comment, a tab, a blank or a literal assignment.
    for line in customizer.splitlines():
        assert (
            line == ""
            or line.startswith(("//", "/*"))
            or re.fullmatch(r"\w+ = [-\d.e\[\], truefals]+;( // \[.*\])?", line)
        ), line
    assert "module legs()" in text and "module top()" in text and "if (legs_on)" in text
    assert "pcg_instance(" in text and "linear_extrude" in text


def test_constructs(tmp_path):
    by_name = {p.stem: emit(p, tmp_path).read_text() for p in SOLIDS}
    assert "rotate_extrude" in by_name["olympic_rings"] and "pcg_torus(" in by_name["olympic_rings"]
    assert "difference()" in by_name["gear"] and "union()" in by_name["gear"]
    assert "pcg_array(" in by_name["bookshelf"] and "pcg_mirror([1, 0, 0])" in by_name["bookshelf"]
    assert "polyhedron(" in by_name["planter"]  # the icosphere, baked
    assert "pcg_sweep(" in by_name["staircase"]
    assert "pcg_f32(" in by_name["staircase"]  # ceil(total_rise / max_riser) as Blender rounds it


def test_a_sheet_is_refused_naming_the_node_and_no_file_is_written(tmp_path, capsys):
    from proc3d.cli import main

    out = tmp_path / "lamp.scad"
    code = main([str(ROOT / "examples" / "lamp.pcg"), "--target", "openscad", "-o", str(out)])
    err = capsys.readouterr().err
    assert code != 0 and not out.exists()
    # The shade, and the arm tapered by set_curve_radius (OpenSCAD sweeps only a fixed profile).
    assert err.count("error[PCG340]") == 2 and "target openscad cannot express 'cone'" in err
    assert "lamp.pcg:32:" in err and "comes from 'set_curve_radius'" in err


@pytest.mark.parametrize(
    ("expr", "what"),
    [
        ("grid()", "'grid': a flat surface"),
        ("fill(rectangle())", "'fill': a flat surface"),
        ("extrude(cube())", "'extrude': its faces come from 'cube', and OpenSCAD extrudes only fills"),
        ("curve_to_mesh(curve_line(), curve_circle())", "without fill_caps"),
        ("curve_to_mesh(rectangle(), curve_circle(), fill_caps=true)", "along a path other than"),
        ("curve_to_mesh(spiral(), curve_circle(0.1), fill_caps=true)", "along a path other than"),
        ("curve_to_mesh(quadratic_bezier(), star(), fill_caps=true)", "along a path other than"),
        ("instance(cube(), cube())", "'instance': it instances on the points of 'cube'"),
        ("extrude(fill(rectangle()) |> R(90, 0, 0))", "'extrude': its faces are not flat in the XY plane"),
        (
            "extrude(fill(realize(instance(line(), rectangle()))))",
            "'extrude': a curve it takes comes from 'instance', which OpenSCAD cannot hold as a curve",
        ),
        # Fields: OpenSCAD's points have no normal; indices restart per component, which one list
        # of points cannot show; copies of two instance nodes have no one body to draw.
        ("instance(grid(), cube(), scale=normal)", "'instance': it reads the normal of a point"),
        (
            "instance(join(line(), curve_line()), cube(), rotation=(0, 0, index * 10))",
            "'instance': its points are mesh vertices and curve points",
        ),
        (
            "rotate_instances(join(instance(line(), cube()), instance(grid(), cube())), rotation=(0, 0, 9))",
            "'rotate_instances': its copies come from 'join'",
        ),
        ('delete(join(instance(line(), cube()), cube()), domain="instance")', "joined with other geometry"),
        ("set_position(cube(), offset=(0, 0, 1))", "'set_position': it moves the vertices"),
        ("delete(cube(), selection=index == 0)", "'delete': it deletes a mesh's points one by one"),
    ],
)
def test_inexpressible_nodes_get_pcg340(expr, what):
    # The node refused is the one OpenSCAD cannot write, and the diagnostic is at its own span: an
    # extrude of a cube is the extrude's refusal (what it extrudes is no faces), not the cube's.
    with pytest.raises(PCGError) as err:
        compile_program(Source(f"out {expr}\n", "x.pcg"), "openscad")
    [d] = err.value.diagnostics
    assert d.code == "PCG340" and d.message.startswith("target openscad cannot express '")
    assert what in d.message
    assert d.span is not None and d.span.col == 5  # `out ` is four characters: the outer node


def test_warn_bakes_a_constant_refused_node_into_a_polyhedron_openscad_renders(tmp_path):
    # Instancing on a sphere's points has no OpenSCAD form; with constant inputs it is baked: a
    # polyhedron, beside the parametric rest, rendered by OpenSCAD as the evaluator computes it.
    text = (
        "in h = 0.5 [0.2, 1]\n"
        "dots = instance(uv_sphere(segments=6, rings=3), cube(size=0.2))\n"
        "out join(dots, cube(size=h) |> T(2, 0, 0))\n"
    )
    with pytest.raises(PCGError):
        compile_program(Source(text, "dots.pcg"), "openscad")
    program, out = compile_program(Source(text, "dots.pcg"), "openscad", unsupported="warn")
    [w] = program.warnings
    assert w.code == "PCG340" and w.severity == "warning" and w.span is not None and w.span.line == 2
    assert "baked into a mesh at its constant inputs" in w.message
    assert "polyhedron(" in str(out) and "h = 0.5; // [0.2:" in str(out)  # h is still a slider
    scad = tmp_path / "dots.scad"
    scad.write_text(str(out))
    for values in ({}, {"h": 0.9}):
        args = [a for k, v in values.items() for a in ("-D", f"{k}={v}")]
        ours = solid(evaluate(check_source(Source(text, "dots.pcg")), values))
        vertices, faces, _ = render(scad, *args)
        assert_same_solid(ours, (vertices, faces), f"dots {values}")


def test_warn_keeps_a_refusal_baking_would_not_fix_or_would_freeze():
    with pytest.raises(PCGError) as err:  # a sheet baked is still a sheet
        compile_program(Source("out grid()\n", "x.pcg"), "openscad", unsupported="warn")
    assert err.value.diagnostics[0].message == (
        "target openscad cannot express 'grid': a flat surface has no volume; "
        "baking it into a mesh would not express it either"
    )
    text = "in n = 8 [3, 16]\nout instance(uv_sphere(segments=n, rings=3), cube(size=0.1))\n"
    with pytest.raises(PCGError) as err:  # its points move with a slider
        compile_program(Source(text, "x.pcg"), "openscad", unsupported="ignore")
    assert err.value.diagnostics[0].message.endswith(
        "it depends on parameter 'n', and baking it would freeze its slider"
    )


def test_parameter_overrides_are_checked():
    with pytest.raises(PCGError) as err:
        compile_program(Source((ROOT / "examples" / "table.pcg").read_text(), "table.pcg"), "openscad", {"nope": 1})
    assert err.value.diagnostics[0].code.startswith("PCG")


HOSTILE = """in PI = 0.5 [0.1, 1] "PI */ cube(100); /*" "line one\\ncube(50);\\t// [1:2:3]" @module
in module = 0.2 [0.1, 1] "x\u2028cube(60);"
in pcg_div = 0.3 [0.1, 1]
cube = cube(size=(PI, module, pcg_div))
union = T(cube, 1, 0, 0)
out join(cube, union)
"""


def test_hostile_names_and_strings_stay_names_and_comments(tmp_path):
    scad = tmp_path / "hostile.scad"
    _, text = compile_program(Source(HOSTILE, "x\n{cube(70);}.pcg"), "openscad")
    scad.write_text(str(text))
    for line in str(text).splitlines():  # every string from the file sits in a comment
        if "cube(" in line and "center = true" not in line:
            assert line.lstrip().startswith("//"), line
    assert "module cube_()" in str(text) and "module union_()" in str(text)
    assert "PI_ = 0.5" in str(text) and "module_ = 0.2" in str(text) and "pcg_div_ = 0.3" in str(text)
    ov, ot, _ = render(scad)
    assert_same_solid(solid(evaluate(check_source(Source(HOSTILE, "x.pcg")))), (ov, ot), "hostile")
    # -D reaches the renamed parameters.
    ov, ot, _ = render(scad, "-D", "PI_=1")
    assert_same_solid(solid(evaluate(check_source(Source(HOSTILE, "x.pcg")), {"PI": 1.0})), (ov, ot), "hostile -D")


VALUE_CASES = [
    "a + b",
    "a - b",
    "a * b",
    "a / b",
    "a / zero",
    "a ** 2",
    "neg ** 0.5",
    "a % b",
    "neg % b",
    "a % zero",
    "min(a, b)",
    "max(a, b)",
    "atan2(a, b)",
    "log(a, 10)",
    "log(neg)",
    "abs(neg)",
    "sqrt(a)",
    "sqrt(neg)",
    "exp(b)",
    "sign(neg)",
    "floor(neg)",
    "ceil(a)",
    "round(half)",
    "round(-half)",
    "trunc(neg)",
    "fract(neg)",
    "sin(a)",
    "cos(a)",
    "tan(b)",
    "asin(b)",
    "acos(a / 2)",
    "atan(a)",
    "radians(a)",
    "degrees(a)",
    "map_range(a, 0, 2, 10, 20)",
    "clamp(a * 9, 0, 5)",
    "lerp(a, b, 0.3)",
    "int(neg)",
    'int(neg, mode="floor")',
    'int(half, mode="round")',
    'int(a, mode="ceil")',
    "switch(a > b, a, b)",
    "switch(a == a + 0.0005, 1.0, 2.0)",
    "(a, b, neg) * (b, a, 2)",
    "(a, b, neg) / (zero, a, 2)",
    "(a, b, neg) % (b, a, 0)",
    "min((a, b, neg), (b, a, 0))",
    "max((a, b, neg), (b, a, 0))",
    "dot((a, b, neg), (b, a, 2))",
    "cross((a, b, neg), (b, a, 2))",
    "distance((a, b, neg), (b, a, 2))",
    "length((a, b, neg))",
    "normalize((a, b, neg))",
    "normalize((zero, zero, zero))",
    "abs((a, b, neg))",
    "floor((a, b, neg))",
    "ceil((a, b, neg))",
    "fract((a, b, neg))",
    "sin((a, b, neg))",
    "cos((a, b, neg))",
    "tan((a, b, neg))",
    "lerp((a, b, neg), (b, a, 2), 0.25)",
    "normalize((a, b, neg)).y",
    "(a, b, neg) * 2",
    "ceil(2.7 / ratio)",
]


def test_value_nodes_agree_with_the_reference():
    """Every value node's OpenSCAD expression, evaluated by OpenSCAD, against the evaluator."""
    from proc3d.geometry.evaluate import Evaluator

    inputs = {"a": 1.3, "b": -0.7, "neg": -2.6, "zero": 0.0, "half": 2.5, "ratio": 0.18}
    header = "".join(f"in {k} = {v} [-5, 5]\n" for k, v in inputs.items())
    body = "".join(f"r{i} = {e}\n" for i, e in enumerate(VALUE_CASES))
    # Each result places a cube, so none is dead code; the echo export never renders them.
    vector = ("(", "min((", "max((", "cross(", "normalize(", "abs((", "floor((", "ceil((", "fract((", "sin((", "cos((")
    vector += ("tan((", "lerp((")
    parts = ", ".join(
        f"transform(cube(), translation=r{i})"
        if e.startswith(vector) and not e.endswith(".y")
        else f"T(cube(), r{i}, 0, 0)"
        for i, e in enumerate(VALUE_CASES)
    )
    src = Source(header + body + f"out join({parts})\n", "values.pcg")
    program, text = compile_program(src, "openscad")
    ev = Evaluator(program)
    ev.run({p.name: p.default for p in program.params})
    expected = {name: ev.values[op] for op, name in ev.program.names.items() if name.startswith("r")}
    tmp = pathlib.Path(os.environ.get("TMPDIR", "/tmp")) / f"pcg-values-{os.getpid()}"
    tmp.mkdir(exist_ok=True)
    scad = tmp / "values.scad"
    names = [f"r{i}" for i in range(len(VALUE_CASES))]
    scad.write_text(str(text) + "\n" + "".join(f'echo("{n}", {n});\n' for n in names))
    done = subprocess.run([openscad(), "-o", str(tmp / "values.echo"), str(scad)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    got = {}
    for line in (tmp / "values.echo").read_text().splitlines():
        m = re.fullmatch(r'ECHO: "(r\d+)", (.*)', line)
        if m:
            got[m[1]] = json.loads(m[2])
    assert sorted(got) == sorted(names)
    for name in names:
        want, have = expected[name], got[name]
        case = VALUE_CASES[int(name[1:])]
        if isinstance(want, tuple):
            np.testing.assert_allclose(have, want, rtol=1e-5, atol=1e-6, err_msg=case)
        else:
            assert float(have) == pytest.approx(float(want), rel=1e-5, abs=1e-6), case


# Counts a slider drives below their minimum: OpenSCAD's model does what Blender does (nothing, a
# clamp, an unchanged curve), so it renders the same solid as the evaluator at each setting. Odd
# counts (3 and 5 here) also check that rotate_extrude starts on +X as Blender's rings do.
DERIVED = (
    "in n = 8 [0, 20]\nin k = 2 [-2, 5]\n"
    "out join(cylinder(vertices=n, side_segments=k) |> T(3, 0, 0), torus(1, 0.3, n, n),\n"
    "  uv_sphere(radius=0.5, segments=n - 3, rings=4) |> T(-3, 0, 0),\n"
    "  curve_to_mesh(curve_line((0, 0, 0), (0, 0, 1)), fillet(rectangle(width=1, height=0.5), radius=0.1, count=k),"
    " fill_caps=true) |> T(0, 3, 0))\n"
)


@pytest.mark.parametrize("values", [{"n": 2, "k": 2}, {"n": 8, "k": 0}, {"n": 0, "k": -1}], ids=str)
def test_derived_counts_out_of_range_match_the_evaluator(tmp_path, values):
    path = tmp_path / "derived.pcg"
    path.write_text(DERIVED)
    scad = emit(path, tmp_path)
    defines = [a for k, v in values.items() for a in ("-D", f"{k}={scad_literal(v)}")]
    ov, ot, log = render(scad, *defines)
    assert "undefined operation" not in log, log
    assert_same_solid(reference(path, values), (ov, ot), f"derived {values}")


def test_a_clockwise_outline_is_filled_facing_up(tmp_path):
    # Blender's Fill Curve faces look up whichever way the outline runs, so the extrusion goes up;
    # the helper reverses a clockwise outline only where it may run clockwise.
    src = tmp_path / "cw.pcg"
    src.write_text("in s = -1.0 [-2, 2]\nout fill(rectangle() |> S(s, 1, 1)) |> extrude(0.5)\n")
    scad = emit(src, tmp_path)
    assert "pcg_fill(" in scad.read_text()
    for values in ({}, {"s": 1.5}):
        defines = [a for k, v in values.items() for a in ("-D", f"{k}={scad_literal(v)}")]
        assert_same_solid(reference(src, values), render(scad, *defines)[:2], f"cw {values}")
    plain = tmp_path / "ccw.pcg"
    plain.write_text("out fill(rectangle()) |> extrude(0.5)\n")
    assert "pcg_fill" not in emit(plain, tmp_path).read_text()


# The curves of issue 16 as OpenSCAD data (helper functions), each at its defaults and with its
# parameters moved, counts below their minimum among them (Blender clamps them).
CURVE_PROGRAMS = [
    (
        # Kept convex: the comparison closes an extrusion's open base with a fan.
        "in n = 5 [-2, 12]\nin t = 10.0 [-40, 40]\nin r = 1.1 [-1, 2]\nout fill(star(n, r, 1.2, t)) |> extrude(0.3)",
        [{}, {"n": 1, "t": -20.0}, {"r": 1.3}],
    ),
    (
        "in k = 0.8 [-1, 3]\nin n = 6 [-2, 40]\n"
        "out instance(spiral(n, k, 1, 0.4, 1.5, reverse=k > 1), cube(size=0.1)) |> realize",
        [{}, {"k": 2.3, "n": 0}, {"k": -0.5}],
    ),
    (
        "in m = (0.5, 2, 1)\nin n = 5 [-2, 40]\nout instance(quadratic_bezier(n, middle=m), cube(size=0.1)) |> realize",
        [{}, {"n": 1, "m": (1.0, -1.0, 0.0)}],
    ),
    (
        "in n = 9 [-2, 40]\nout fill(resample_curve(fillet(rectangle(2, 1), 0.3, 3), n)) |> extrude(0.2)",
        [{}, {"n": 4}],
    ),
    (
        "in n = 7 [-2, 40]\nout instance(resample_curve(spiral(8, 1.5), n), ico_sphere(0.1, 1)) |> realize",
        [{}, {"n": 0}],
    ),
    (
        "in s = 0.1 [-1, 2]\nin e = 0.8 [-1, 2]\nout instance(trim_curve(star(5), s, e), cube(size=0.1)) |> realize",
        [{}, {"s": 0.7, "e": 0.2}, {"s": -0.5, "e": 1.5}, {"s": 0.6, "e": 0.6}],
    ),
    (
        "in s = 0.2 [-1, 2]\nin e = 0.9 [-1, 2]\n"
        "out instance(trim_curve(quadratic_bezier(7), s, e), cube(size=0.1)) |> realize",
        [{}, {"s": 0.7, "e": 0.2}, {"e": 1.5}],
    ),
    ("out curve_to_mesh(curve_line((0, 0, 0), (0, 0, 1)), star(5, 0.2, 0.5, 10), fill_caps=true)", [{}]),
]


@pytest.mark.parametrize(("text", "settings"), CURVE_PROGRAMS, ids=[f"curves{i}" for i in range(len(CURVE_PROGRAMS))])
def test_curves_are_data_openscad_computes_as_the_evaluator(tmp_path, text, settings):
    src = tmp_path / "curves.pcg"
    src.write_text(text + "\n")
    scad = emit(src, tmp_path)
    for values in settings:
        defines = [a for k, v in values.items() for a in ("-D", f"{k}={scad_literal(v)}")]
        assert_same_solid(reference(src, values), render(scad, *defines)[:2], f"{text} at {values}")


def test_blenders_hash_is_computed_by_openscad_bit_for_bit(tmp_path):
    """The random helpers (lookup3 in uint32 arithmetic, float32 steps) give exactly the numbers
    of proc3d.ir.blender_hash, itself checked against bpy: seeds stay sliders in OpenSCAD."""
    import random

    from proc3d.backends.openscad.helpers import helper_text
    from proc3d.ir import blender_hash as bh

    rng = random.Random(16)
    cases = [(rng.randint(-10000, 10000), rng.randint(0, 100000)) for _ in range(150)] + [(0, 0), (-1, 2**31 - 1)]
    lines = [helper_text(["pcg_hash", "pcg_random_float", "pcg_random_vector", "pcg_random_bool"])]
    for seed, ident in cases:
        f, v = bh.random_float(-0.3, 2.7, ident, seed), bh.random_vector((-1, 0, 2), (1, 5, 3), ident, seed)
        b = "true" if bh.random_bool(0.4, ident, seed) else "false"
        checks = (
            f"pcg_hash([{seed}, {ident}]) == {bh.hash_uint(seed % 2**32, ident)}",
            f"pcg_hash([{ident}, {seed}, 2]) == {bh.hash_uint(ident, seed % 2**32, 2)}",
            f"pcg_random_float(-0.3, 2.7, {ident}, {seed}) == {f!r}",
            f"pcg_random_vector([-1, 0, 2], [1, 5, 3], {ident}, {seed}) == [{', '.join(repr(c) for c in v)}]",
            f"pcg_random_bool(0.4, {ident}, {seed}) == {b}",
        )
        lines.append(f'echo("{seed},{ident}", {" && ".join(checks)});')
    scad = tmp_path / "hash.scad"
    scad.write_text("\n".join(lines) + "\n")
    done = subprocess.run([openscad(), "-o", str(tmp_path / "hash.echo"), str(scad)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    echoed = [line for line in (tmp_path / "hash.echo").read_text().splitlines() if line.startswith("ECHO")]
    assert len(echoed) == len(cases)
    wrong = [line for line in echoed if not line.endswith(", true")]
    assert wrong == []


# Per-copy variation (fields) as OpenSCAD `for` loops over the copies, each program at its defaults
# and with its sliders moved (counts to 0 among them). Each source of points is here, since a field
# of the index needs the points in Blender's order.
FIELD_PROGRAMS = [
    (
        "in n = 9 [0, 30]\nin turn = 20.0 [0, 90]\n"
        "out instance(line(n, offset=(0.3, 0, 0)), cube(size=(0.2, 0.05, 0.1)), rotation=(0, 0, index * turn),"
        " scale=(1, 1, 1 + index * 0.2), selection=index % 3 != 1) |> realize",
        [{}, {"n": 0}, {"n": 2, "turn": 45.0}],
    ),
    (
        "in seed = 3 [0, 100]\nin k = 5 [2, 9]\n"
        "out instance(grid(2, 1, k, 3), cube(size=0.15), rotation=random_value((0, 0, 0), (0, 30, 90), seed=seed),"
        " selection=random_bool(0.7, seed=seed + 1)) |> realize",
        [{}, {"seed": 57, "k": 2}],
    ),
    (
        "in n = 7 [3, 20]\nin f = 1.0 [0, 1]\n"
        "out instance(circle(1, n), cube(size=(0.4, 0.05, 0.1)) |> T(0.2, 0, 0),"
        " rotation=align_rotation(position, factor=f)) |> realize",
        [{}, {"n": 3, "f": 0.4}],
    ),
    (
        "in seed = 1 [0, 50]\n"
        "out instance(fillet(rectangle(2, 1), 0.3, 2), cube(size=0.1), scale=(1, 1, 1 + index * 0.3),"
        " rotation=(0, 0, random_int(0, 3, seed=seed) * 30)) |> realize",
        [{}, {"seed": 9}],
    ),
    (
        "in n = 6 [1, 12]\n"
        "out instance(join(star(n, 0.5, 1) |> T(0, 0, 1), spiral(8, 1)), ico_sphere(0.06, 1),"
        " scale=0.5 + index * 0.05) |> realize",
        [{}, {"n": 3}],
    ),
    (
        "in local = true\nin twist = 12.0 [0, 45]\n"
        "rows = instance(line(6, offset=(0, 0, 0.2)), cube(size=(1, 0.1, 0.05)), rotation=(10, 0, 0)) |> T(0.5, 0, 0)\n"
        "turned = rotate_instances(rows, rotation=(0, index * twist, index * twist), pivot=(0.3, 0, 0),"
        " local_space=local)\n"
        "moved = translate_instances(turned, translation=(0.1 * index, 0, 0), local_space=local, selection=index > 1)\n"
        "grown = scale_instances(moved, scale=(1, 1 + index * 0.3, 1), center=position * 0.1, local_space=local)\n"
        'kept = delete(grown, selection=index == 2, domain="instance")\n'
        "out realize(rotate_instances(kept, rotation=(0, 0, index * 5)))",
        [{}, {"local": False}, {"twist": 40.0}],
    ),
]


@pytest.mark.parametrize(("text", "settings"), FIELD_PROGRAMS, ids=[f"fields{i}" for i in range(len(FIELD_PROGRAMS))])
def test_fields_are_loops_openscad_computes_as_the_evaluator(tmp_path, text, settings):
    src = tmp_path / "fields.pcg"
    src.write_text(text + "\n")
    scad = emit(src, tmp_path)
    assert "for (pcg_m = " in scad.read_text()
    for values in settings:
        defines = [a for k, v in values.items() for a in ("-D", f"{k}={scad_literal(v)}")]
        assert_same_solid(reference(src, values), render(scad, *defines)[:2], f"{text} at {values}")
