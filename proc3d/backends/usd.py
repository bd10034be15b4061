"""Target `usd`: an OpenUSD stage (.usda text), written without pxr (usd-core validates it in tests).

The stage is Z-up in metres, with a root `Xform` named after the program as default prim. The
prim hierarchy follows the program's structure, evaluated at the parameter values:
- a named `join` is an `Xform` holding its parts (an unnamed one adds no level);
- `transform` is an `Xform` with translate / rotateXYZ (degrees) / scale ops;
- `instance` is a `PointInstancer` whose prototype is the instanced subtree;
- a `switch` whose condition is a bool parameter used for nothing else is a variant set named after
  the parameter ("on" / "off", selected by its value); other switches are decided by their value;
- a cube, a cylinder or cone with flat n-gon caps, and a UV sphere are native gprims (Cube,
  Cylinder, Cone, Sphere) carrying their PCG resolution as `pcg:vertices` (or `pcg:segments`,
  `pcg:rings`);
- any other geometry is a `Mesh` per PCG part in it (named after the part), from the reference
  evaluator.
Prims are named after their PCG names (an unnamed part after its node and a counter); siblings that
want the same name get `name_N` suffixes that no sibling wants (`templating.unique_names`), so names are unique
by construction. Parameters are custom attributes `userProperties:NAME` holding the value, with
label, description, default, min and max in their customData; every string goes through
`templating.usd_string`.
`-o x.usdc` / `-o x.usdz` converts the text with usd-core. An instance's rotation and scale are
per instance when `instance` takes them as fields (docs/language.md, "Fields").
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from proc3d.backends import Target
from proc3d.backends.support import evaluated
from proc3d.backends.templating import Code, generated_by, render, unique_names, usd_string
from proc3d.diagnostics import Diagnostic, PCGError, Source
from proc3d.geometry.data import EMPTY, GeometrySet, Mesh
from proc3d.geometry.evaluate import Evaluator, Invalid
from proc3d.geometry.fields import Field
from proc3d.geometry.operations import realize
from proc3d.ir.core import Op, Program
from proc3d.ir.table import NODES
from proc3d.ir.types import GeometryType
from proc3d.literals import usd as _value

_TYPES = {"float": "double", "int": "int", "bool": "bool", "vector": "double3"}


def _vec3(rows: np.ndarray[Any, Any]) -> str:
    # repr of each float once (literals.shortest's text), then one join: half the time of a format
    # per row, for a million rows.
    flat = list(map(repr, rows.astype(np.float32).astype(float).ravel().tolist()))
    return ", ".join([f"({x}, {y}, {z})" for x, y, z in zip(flat[0::3], flat[1::3], flat[2::3], strict=True)])


@dataclass
class Prim:
    """One prim to write: its type, name, attribute lines, children and variant sets."""

    kind: str  # Xform, Mesh, PointInstancer, Scope
    name: str
    attrs: list[str] = field(default_factory=list)
    children: list[Prim] = field(default_factory=list)
    variants: list[tuple[str, str, dict[str, list[Prim]]]] = field(default_factory=list)  # (set, selection, {v: prims})
    metadata: list[str] = field(default_factory=list)


def _mesh_prims(name: str, mesh: Mesh) -> list[Prim]:
    """One `Mesh` per part of the evaluated mesh, named after the part (faces of no part after
    `name`), in order of first appearance: the stage keeps the PCG names a `set_position` or a
    realized instance carries, as the glTF nodes do."""
    corner_part = np.repeat(mesh.face_part, mesh.face_sizes)
    prims = []
    for index in dict.fromkeys(mesh.face_part.tolist()):
        faces = mesh.face_part == index
        part = mesh.parts[index] if index >= 0 else name
        prims.append(_mesh_prim(part, mesh.vertices, mesh.face_sizes[faces], mesh.corners[corner_part == index]))
    return prims


def _mesh_prim(
    name: str, vertices: np.ndarray[Any, Any], sizes: np.ndarray[Any, Any], corners: np.ndarray[Any, Any]
) -> Prim:
    used, local = np.unique(corners, return_inverse=True)
    points = vertices[used]
    attrs = [
        f"float3[] extent = [{_vec3(np.stack([points.min(axis=0), points.max(axis=0)]))}]",
        f"int[] faceVertexCounts = [{', '.join(str(int(n)) for n in sizes)}]",
        f"int[] faceVertexIndices = [{', '.join(str(int(i)) for i in local.ravel())}]",
        f"point3f[] points = [{_vec3(points)}]",
        'uniform token subdivisionScheme = "none"',
    ]
    return Prim("Mesh", name, attrs)


def _quaternion(r: tuple[float, float, float]) -> tuple[float, float, float, float]:
    """(w, x, y, z) of Blender's Euler XYZ rotation: q = qz · qy · qx."""
    cx, cy, cz = (math.cos(a / 2) for a in r)
    sx, sy, sz = (math.sin(a / 2) for a in r)
    return (
        cz * cy * cx + sz * sy * sx,
        cz * cy * sx - sz * sy * cx,
        cz * sy * cx + sz * cy * sx,
        sz * cy * cx - cz * sy * sx,
    )


def _quat(q: tuple[float, float, float, float]) -> str:
    return f"({', '.join(_value(c) for c in q)})"


def _orientation_and_scale(m: Any) -> tuple[tuple[float, float, float, float], tuple[float, float, float]]:
    """(w, x, y, z) and scale of an instance transform T·R·S (R a rotation, S diagonal), as a
    PointInstancer holds them; a mirroring scale keeps its sign on X."""
    a = np.asarray(m, dtype=np.float64)[:3, :3]
    s = np.linalg.norm(a, axis=0)
    if np.linalg.det(a) < 0:
        s[0] = -s[0]
    r = a / np.where(s == 0, 1.0, s)[None, :]
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    # Shepperd's method: the largest of the four candidates keeps the square root well conditioned.
    if tr > 0:
        k = 2.0 * math.sqrt(1.0 + tr)
        q = (k / 4, (r[2, 1] - r[1, 2]) / k, (r[0, 2] - r[2, 0]) / k, (r[1, 0] - r[0, 1]) / k)
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        k = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = ((r[2, 1] - r[1, 2]) / k, k / 4, (r[0, 1] + r[1, 0]) / k, (r[0, 2] + r[2, 0]) / k)
    elif r[1, 1] > r[2, 2]:
        k = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = ((r[0, 2] - r[2, 0]) / k, (r[0, 1] + r[1, 0]) / k, k / 4, (r[1, 2] + r[2, 1]) / k)
    else:
        k = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = ((r[1, 0] - r[0, 1]) / k, (r[0, 2] + r[2, 0]) / k, (r[1, 2] + r[2, 1]) / k, k / 4)
    w, x, y, z = (float(c) for c in q)
    return (w, x, y, z), (float(s[0]), float(s[1]), float(s[2]))


class _Reached(Mapping[Op, Any]):
    """The evaluator's values as the writer reads them. A variant set writes both branches of a
    switch, so a value the defaults never reach can land in the file: one that could not be
    computed (a non-finite size) is then its node's diagnostic, never a half-written prim."""

    def __init__(self, values: Mapping[Op, Any], source: Source | None) -> None:
        self._values, self._source = values, source

    def __getitem__(self, op: Op) -> Any:
        value = self._values[op]
        if isinstance(value, Invalid):
            raise PCGError([value.diagnostic], self._source)
        return value

    def __iter__(self) -> Iterator[Op]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)


class _Builder:
    def __init__(self, program: Program) -> None:
        self.evaluator = Evaluator(program)
        self.program = self.evaluator.program
        values = {p.name: p.default for p in self.program.params}
        self.evaluator.run(values)
        self.values = _Reached(self.evaluator.values, self.program.source)
        self.params = {p.name: p for p in self.program.params}
        self.variant_params = self._variant_params()
        self.counter = 0

    def _variant_params(self) -> set[str]:
        # A bool parameter becomes a variant set when every use of it is a switch's condition.
        live = self.program.live()
        uses = Counter(str(o.attr("name")) for op in live for o in op.operands if o.name == "param")
        conditions = [NODES["switch"].bind(op).condition for op in live if op.name == "switch"]
        as_condition = Counter(str(c.attr("name")) for c in conditions if c.name == "param")
        return {name for name, n in uses.items() if self.params[name].type.name == "bool" and as_condition[name] == n}

    def name(self, op: Op) -> str:
        named = self.program.names.get(op)
        if named:
            return named
        self.counter += 1
        return f"{op.name}_{self.counter}"

    def geometry(self, op: Op) -> GeometrySet:
        value = self.values.get(op, EMPTY)
        return value if isinstance(value, GeometrySet) else EMPTY

    def tree(self, op: Op) -> list[Prim]:
        prims = self._tree(op)
        named = self.program.names.get(op)
        if named and not (len(prims) == 1 and prims[0].name == named):
            return [Prim("Xform", named, children=prims)]  # keep the PCG name as a level
        return prims

    def _tree(self, op: Op) -> list[Prim]:
        if op.name == "empty":
            return []
        if op.name == "realize":
            return self.tree(NODES["realize"].bind(op).geometry)
        if op.name == "join":
            return [p for o in NODES["join"].bind(op).geometry for p in self.tree(o)]
        if op.name == "transform":
            placed = NODES["transform"].bind(op)
            t, r, s = (self.values[o] for o in (placed.translation, placed.rotation, placed.scale))
            ops = [
                f"double3 xformOp:translate = {_value(t)}",
                f"float3 xformOp:rotateXYZ = {_value((math.degrees(r[0]), math.degrees(r[1]), math.degrees(r[2])))}",
                f"float3 xformOp:scale = {_value(s)}",
                'uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ", "xformOp:scale"]',
            ]
            return [Prim("Xform", self.name(op), ops, self.tree(placed.geometry))]
        if op.name == "switch" and isinstance(op.type, GeometryType):
            switch = NODES["switch"].bind(op)
            cond, on, off = switch.condition, switch.on_true, switch.on_false
            if cond.name == "param" and str(cond.attr("name")) in self.variant_params:
                pname = str(cond.attr("name"))
                selection = "on" if self.values[cond] else "off"
                return [
                    Prim(
                        "Xform",
                        self.name(op),
                        variants=[(pname, selection, {"on": self.tree(on), "off": self.tree(off)})],
                    )
                ]
            return self.tree(on if self.values[cond] else off)
        if op.name == "instance":
            return [self._instancer(op)]
        gprim = self._gprim(op)
        if gprim is not None:
            return [gprim]
        mesh = realize(self.geometry(op)).mesh
        if mesh is None or not len(mesh.face_sizes):
            return []
        return _mesh_prims(self.name(op), mesh)

    def _gprim(self, op: Op) -> Prim | None:
        """A native gprim where one has the primitive's exact shape; its PCG resolution rides along
        as `pcg:` attributes, so a tool can tessellate it as Blender does (the tests do)."""
        a = NODES[op.name].bind([self.values[o] for o in op.operands])
        name = self.name(op)
        if op.name == "cube" and [a.vertices_x, a.vertices_y, a.vertices_z] == [2, 2, 2]:
            sx, sy, sz = a.size
            return Prim(
                "Cube",
                name,
                [
                    "double size = 1",
                    "float3[] extent = [(-0.5, -0.5, -0.5), (0.5, 0.5, 0.5)]",
                    f"float3 xformOp:scale = {_value((sx, sy, sz))}",
                    'uniform token[] xformOpOrder = ["xformOp:scale"]',
                ],
            )
        round_ = op.name in ("cylinder", "cone")
        flat_caps = op.attr("fill") == "ngon" and [a.side_segments, a.fill_segments] == [1, 1] if round_ else False
        if op.name == "cylinder" and flat_caps and a.radius > 0:
            r, h, n = a.radius, a.depth, a.vertices
            return Prim("Cylinder", name, self._round(r, h, n))
        if op.name == "cone" and flat_caps and a.radius_top == 0 and a.radius_bottom > 0:
            r, h, n = a.radius_bottom, a.depth, a.vertices
            # USD's cone is centred with its apex up; Blender's stands on z = 0.
            lift = [
                f"double3 xformOp:translate = (0.0, 0.0, {_value(h / 2)})",
                'uniform token[] xformOpOrder = ["xformOp:translate"]',
            ]
            return Prim("Cone", name, self._round(r, h, n) + lift)
        if op.name == "uv_sphere" and a.radius > 0:
            r, seg, rings = a.radius, a.segments, a.rings
            lo, hi = _value(-r), _value(r)
            return Prim(
                "Sphere",
                name,
                [
                    f"double radius = {hi}",
                    f"float3[] extent = [({lo}, {lo}, {lo}), ({hi}, {hi}, {hi})]",
                    f"custom int pcg:segments = {seg}",
                    f"custom int pcg:rings = {rings}",
                ],
            )
        return None

    @staticmethod
    def _round(r: float, h: float, n: int) -> list[str]:
        lo, hi, bottom, top = _value(-r), _value(r), _value(-h / 2), _value(h / 2)
        return [
            'uniform token axis = "Z"',
            f"double radius = {hi}",
            f"double height = {_value(h)}",
            f"float3[] extent = [({lo}, {lo}, {bottom}), ({hi}, {hi}, {top})]",
            f"custom int pcg:vertices = {n}",
        ]

    def _instancer(self, op: Op) -> Prim:
        placed = NODES["instance"].bind(op)
        inst_op, rot_op, scale_op = placed.instance, placed.rotation, placed.scale
        instances = self.geometry(op).instances
        positions = instances[0].transforms[:, :3, 3] if instances else np.zeros((0, 3))
        n = len(positions)
        rotation, scale = self.values[rot_op], self.values[scale_op]
        if isinstance(rotation, Field) or isinstance(scale, Field):  # per instance: read off its transform
            mats = instances[0].transforms if instances else np.zeros((0, 4, 4))
            quats, scales = zip(*(_orientation_and_scale(m) for m in mats), strict=True) if n else ((), ())
        else:
            quats, scales = (_quaternion(rotation),) * n, (scale,) * n
        name = self.name(op)
        proto = Prim("Xform", "proto", children=self.tree(inst_op))
        attrs = [
            f"point3f[] positions = [{_vec3(positions)}]",
            # Half precision leaves a quaternion up to 5e-4 off unit length, which scales the copy
            # (a golden's volume moved 1e-3): quatf `orientationsf` takes precedence where read
            # (USD 23.11 and later); `orientations` stays for older readers.
            f"quath[] orientations = [{', '.join(_quat(q) for q in quats)}]",
            f"quatf[] orientationsf = [{', '.join(_quat(q) for q in quats)}]",
            f"float3[] scales = [{', '.join(_value(s) for s in scales)}]",
            f"int[] protoIndices = [{', '.join(['0'] * n)}]",
            "rel prototypes = <PROTO>",  # the path is filled in when the prim's place is known
        ]
        return Prim("PointInstancer", name, attrs, [Prim("Scope", "Prototypes", children=[proto])])


def _unique(prims: list[Prim]) -> None:
    # USD refuses a layer with two siblings of one name.
    for prim, name in zip(prims, unique_names([p.name for p in prims]), strict=True):
        prim.name = name


def _lines(prim: Prim, path: str, indent: int) -> list[str]:
    pad = "    " * indent
    here = f"{path}/{prim.name}"
    meta = list(prim.metadata)
    for vset, selection, _ in prim.variants:
        meta += [
            f"variants = {{ string {vset} = {usd_string(selection)} }}",
            f"prepend variantSets = {usd_string(vset)}",
        ]
    head = f"{pad}def {prim.kind} {usd_string(prim.name)}"
    out = [head + (" (" if meta else "")]
    if meta:
        out += [f"{pad}    {m}" for m in meta] + [f"{pad})"]
    out.append(f"{pad}{{")
    for a in prim.attrs:
        out.append(f"{pad}    {a.replace('<PROTO>', f'<{here}/Prototypes/proto>')}")
    _unique(prim.children)
    for child in prim.children:
        out += _lines(child, here, indent + 1)
    for vset, _, options in prim.variants:
        out.append(f"{pad}    variantSet {usd_string(vset)} = {{")
        for variant, prims in options.items():
            out.append(f"{pad}        {usd_string(variant)} {{")
            _unique(prims)
            for child in prims:
                out += _lines(child, here, indent + 3)
            out.append(f"{pad}        }}")
        out.append(f"{pad}    }}")
    out.append(f"{pad}}}")
    return out


def emit(program: Program) -> str:
    b = _Builder(program)
    root = Prim("Xform", program.name, metadata=['kind = "component"'])
    declared = {spec.name: spec for spec, _ in program.baked}
    for current in b.program.params:
        spec = declared.get(current.name, current)  # the declared default, before any --set
        t = _TYPES[spec.type.name]
        data = [f"string label = {usd_string(spec.display_label)}"]
        if spec.description:
            data.append(f"string description = {usd_string(spec.description)}")
        data.append(f"{t} default = {_value(spec.default)}")
        if spec.min is not None and spec.max is not None:
            data += [f"{t} min = {_value(spec.min)}", f"{t} max = {_value(spec.max)}"]
        root.attrs.append(
            f"custom {t} userProperties:{spec.name} = {_value(current.default)} (\n"
            + "        customData = {\n"
            + "".join(f"            {d}\n" for d in data)
            + "        }\n    )"
        )
    root.children = b.tree(b.program.output)
    return render(
        "usd/stage.usda.j2",
        name=program.name,
        doc=f"Generated by {generated_by(program)}",
        body=Code("\n".join(_lines(root, "", 0))),  # every name and string in it through usd_string
    )


def write_binary(program: Program, usda: str, out_path: str) -> None:
    """.usdc (Sdf's crate format) or .usdz (a package of the .usdc), through usd-core; whole or
    not at all, by proc3d.output's rules.

    The text is parsed from memory (no .usda copy on disk: for a big program that copy was a
    100 MB file that a killed run left in /tmp). The crate goes to a temporary file beside the
    output. A usdz entry's zip timestamp is the crate file's modification time, in local time
    (SdfZipFileWriter::AddFile): the crate is stamped 1980-01-01 00:00 local time (the zip
    format's first day) before it is packed, so the package's bytes are the same on every run and
    in every time zone. The entry is named after the program, not the temporary file."""
    import os
    import time

    from proc3d.optional import require
    from proc3d.output import output_file, scratch_file

    name = os.path.basename(out_path)
    sdf = require("pxr.Sdf", f"writing {name}", alternative="write .usda", source=program.source)
    utils = require("pxr.UsdUtils", f"writing {name}", alternative="write .usda", source=program.source)
    suffix = os.path.splitext(out_path)[1].lower()
    with output_file(out_path, suffix) as partial:
        layer = sdf.Layer.CreateAnonymous(".usda")
        if not layer.ImportFromString(usda):
            raise AssertionError("usd-core refused the .usda the usd target wrote")
        if suffix == ".usdc":
            _usd_step(lambda: layer.Export(partial), "export the stage", out_path, partial)
            return
        with scratch_file(os.path.dirname(partial), ".usdc") as crate:
            _usd_step(lambda: layer.Export(crate), "export the stage", out_path, partial)
            first_day = time.mktime((1980, 1, 1, 0, 0, 0, 0, 0, -1))
            os.utime(crate, (first_day, first_day))
            package = sdf.AssetPath(crate)
            entry = f"{program.name}.usdc"
            _usd_step(lambda: utils.CreateNewUsdzPackage(package, partial, entry), "pack it", out_path, partial)


def _usd_step(step: Callable[[], bool], what: str, out_path: str, partial: str) -> None:
    """usd-core reports a failed write by a False or a Tf error, not an errno: a diagnostic, PCG073
    when the disk it was writing to is (nearly) full, else PCG075 with usd-core's own words."""
    import os
    import re

    try:
        if step():
            return
        reason = "it gave no reason (see above)"
    except Exception as err:  # pxr.Tf.ErrorException: "Error in 'func' at line N in file F : 'what'"
        text = (str(err).strip().splitlines() or [type(err).__name__])[-1].strip()
        quoted = re.search(r" : '(.*)'$", text)
        reason = quoted[1] if quoted else text
    try:
        st = os.statvfs(os.path.dirname(partial))
        full = st.f_bavail * st.f_frsize < 1 << 20
    except OSError:
        full = False
    code, hint = ("PCG073", "free some space, or write elsewhere") if full else ("PCG075", "check the path")
    message = f"cannot write '{out_path}': usd-core could not {what}" + (
        ": no space left on the device" if full else f": {reason}"
    )
    raise PCGError([Diagnostic(code, message, None, hint)], Source("", out_path))


def _binary(program: Program, usda: str | bytes, path: str) -> None:
    write_binary(program, str(usda), path)


TARGET = Target(
    name="usd",
    description="OpenUSD stage (.usda): Xforms, PointInstancers and variant sets following the program",
    extension=".usda",
    baked=False,  # the stage keeps switches on bool parameters as variant sets
    native=frozenset(),
    emit=emit,
    writers={".usdc": _binary, ".usdz": _binary},  # the extension picks the USD format
    supports=evaluated,  # what it does not write as a gprim or an instancer is the evaluator's mesh
)
