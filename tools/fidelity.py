"""The cross-target fidelity matrix: every golden program through every target's real tool.

    python tools/fidelity.py [--write docs/fidelity.md] [--only NAME ...] [--targets T ...]

Each program (examples/ and tests/golden/) runs at three settings: its defaults; every number at
its maximum with every bool flipped; every number at its minimum. Each target's output goes
through the real tool and is compared with the reference evaluator:

- blender: the emitted script run by Blender 5.0.1 (the bpy wheel), the modifier evaluated at
  each setting; the mesh compared vertex for vertex (as sets for extrude, fill and ico_sphere; by
  bounds and volume for booleans). Deviation: the largest bounds difference.
- infinigen: the emitted NodeWrangler code run by the real infinigen 1.15.5 on Blender 4.2.0, the
  same comparison.
- openscad: rendered to STL by Debian's openscad 2021.01 with -D overrides; bounds within 1e-4,
  volume within 1e-3 relative, symmetric Chamfer within 1e-3 of the diagonal, against the union
  of the evaluator's pieces. Deviation: Chamfer / diagonal.
- usd: opened by usd-core; no UsdValidation errors; the tessellated stage's signed volume within
  1e-3 and Chamfer within 1e-3 of the diagonal. Deviation: Chamfer / diagonal.
- gltf: the .glb checked by the Khronos validator (0 errors, 0 warnings), then reloaded with
  trimesh: the same vertex count and bounds within 1e-5 (back from Y-up). Deviation: bounds.

A cell is green (every setting passed), red (one failed; the reason is printed) or n/a (the
target refuses the program by design, with its diagnostic). The comparisons are the test
suite's (tests/meshcompare.py and the round-trip tests), imported from tests/.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))  # the comparisons the tests use

from proc3d.backends.blender_graph import blender_graph  # noqa: E402,F401  (keeps the graph code imported)
from proc3d.diagnostics import Diagnostics, PCGError, Source  # noqa: E402
from proc3d.driver import check_source, compile_program  # noqa: E402
from proc3d.geometry.data import Mesh  # noqa: E402
from proc3d.geometry.evaluate import evaluate  # noqa: E402
from proc3d.ir.core import Program, Value  # noqa: E402
from proc3d.ir.passes import specialize  # noqa: E402

TARGETS = ("blender", "infinigen", "openscad", "usd", "gltf")
TOOLS = {
    "blender": "Blender 5.0.1",
    "infinigen": "infinigen 1.15.5 on Blender 4.2.0",
    "openscad": "openscad 2021.01",
    "usd": "usd-core",
    "gltf": "gltf-validator + trimesh",
}


@dataclass
class Cell:
    status: str  # "pass", "fail" or "n/a"
    deviation: float = 0.0
    note: str = ""

    def text(self) -> str:
        if self.status == "n/a":
            return "n/a"
        mark = "✓" if self.status == "pass" else "✗"
        return f"{mark} {self.deviation:.1e}"


def corpus() -> list[pathlib.Path]:
    return sorted(
        [*(ROOT / "examples").glob("*.pcg"), *(ROOT / "tests" / "golden").glob("*.pcg")], key=lambda p: p.stem
    )


def settings_for(program: Program) -> list[dict[str, Value]]:
    from conftest import settings_for as shared

    result: list[dict[str, Value]] = shared(program)
    return result


@dataclass
class Case:
    path: pathlib.Path
    program: Program
    settings: list[dict[str, Value]]

    @property
    def name(self) -> str:
        return self.path.stem

    def source(self) -> Source:
        return Source(self.path.read_text(encoding="utf-8"), self.path.name)

    def reference(self, setting: dict[str, Value]) -> Mesh:
        return evaluate(self.program, specialize.check_values(self.program, setting, Diagnostics()))


def env_python(script: str) -> str:
    done = subprocess.run([str(ROOT / "tools" / script)], capture_output=True, text=True, check=True)
    return done.stdout.strip().splitlines()[-1]


def bounds_gap(a: np.ndarray[Any, Any], b: np.ndarray[Any, Any]) -> float:
    if not len(a) and not len(b):
        return 0.0
    if not len(a) or not len(b):
        return float("inf")
    return float(max(np.abs(a.min(0) - b.min(0)).max(), np.abs(a.max(0) - b.max(0)).max()))


def combine(results: list[tuple[bool, float, str]]) -> Cell:
    ok = all(r[0] for r in results)
    note = next((r[2] for r in results if not r[0]), "")
    return Cell("pass" if ok else "fail", max((r[1] for r in results), default=0.0), note)


# ── columns ──────────────────────────────────────────────────────────────────────────────────


def blender_column(cases: list[Case], target: str, python: str, tmp: pathlib.Path) -> dict[str, Cell]:
    from conftest import load_results
    from meshcompare import assert_same

    jobs = []
    for c in cases:
        _, code = compile_program(c.source(), target)
        script = tmp / f"{c.name}_{target}.py"
        script.write_text(str(code))
        jobs.append({"script": str(script), "kind": target, "settings": c.settings})
    (tmp / f"{target}.json").write_text(json.dumps(jobs))
    out = tmp / f"{target}_out"
    done = subprocess.run(
        [python, str(ROOT / "proc3d" / "blender_runner.py"), "--scripts", str(tmp / f"{target}.json"), str(out)],
        capture_output=True,
        text=True,
        timeout=3600,
    )
    if done.returncode != 0:
        return {c.name: Cell("fail", note=done.stderr[-300:]) for c in cases}
    results = load_results(out, [len(c.settings) for c in cases])
    cells = {}
    for i, c in enumerate(cases):
        rows = []
        for j, setting in enumerate(c.settings):
            theirs = results[(i, j)]
            if isinstance(theirs, str):
                rows.append((False, float("inf"), theirs.strip().splitlines()[-1][:200]))
                continue
            ours = c.reference(setting)
            gap = bounds_gap(ours.vertices, theirs["vertices"])
            try:
                assert_same(c.program, ours, theirs, f"{c.name} {setting}", blender42=target == "infinigen")
                rows.append((True, gap, ""))
            except AssertionError as err:
                rows.append((False, gap, " ".join(str(err).split())[:200]))  # the message's first line names the case
        cells[c.name] = combine(rows)
    return cells


def openscad_column(cases: list[Case], tmp: pathlib.Path) -> dict[str, Cell]:
    from meshcompare import solid, surface_gaps
    from test_openscad import render, scad_literal

    def one(c: Case) -> Cell:
        try:
            _, text = compile_program(c.source(), "openscad")
        except PCGError as err:
            return Cell("n/a", note=f"{err.diagnostics[0].code}: {err.diagnostics[0].message}")
        scad = tmp / f"{c.name}.scad"
        scad.write_text(str(text))
        rows = []
        for setting in c.settings:
            defines = [a for k, v in setting.items() for a in ("-D", f"{k}={scad_literal(v)}")]
            try:
                ov, ot, _ = render(scad, *defines)
            except AssertionError as err:
                rows.append((False, float("inf"), str(err).strip().splitlines()[0][:200]))
                continue
            gaps, dev = surface_gaps(solid(c.reference(setting)), (ov, ot))
            rows.append((not gaps, dev, ", ".join(gaps)))
        return combine(rows)

    with ThreadPoolExecutor(2) as pool:  # CGAL is single-threaded; the machine has two cores
        return dict(zip([c.name for c in cases], pool.map(one, cases), strict=True))


def usd_column(cases: list[Case], tmp: pathlib.Path) -> dict[str, Cell]:
    from pxr import Usd
    from test_usd import surface_gaps_of, validation_errors

    cells = {}
    for c in cases:
        rows = []
        for k, setting in enumerate(c.settings):
            _, text = compile_program(c.source(), "usd", setting)
            path = tmp / f"{c.name}-{k}.usda"
            path.write_text(str(text))
            stage = Usd.Stage.Open(str(path))
            errors = validation_errors(stage)
            ours = c.reference(setting)
            if errors:
                rows.append((False, float("inf"), errors[0][:200]))
                continue
            if not len(ours.face_sizes):
                rows.append((True, 0.0, ""))
                continue
            gaps, dev = surface_gaps_of(stage, ours)
            rows.append((not gaps, dev, ", ".join(gaps)))
        cells[c.name] = combine(rows)
    return cells


def gltf_column(cases: list[Case], tmp: pathlib.Path) -> dict[str, Cell]:
    import trimesh

    modules = pathlib.Path(env_python("gltf_validator_env.sh")) / "node_modules"
    files: list[tuple[Case, dict[str, Value], pathlib.Path]] = []
    for c in cases:
        for k, setting in enumerate(c.settings):
            _, data = compile_program(c.source(), "glb", setting)
            path = tmp / f"{c.name}-{k}.glb"
            path.write_bytes(data if isinstance(data, bytes) else data.encode())
            files.append((c, setting, path))
    done = subprocess.run(
        ["node", str(ROOT / "tools" / "validate_gltf.cjs"), *(str(f) for _, _, f in files)],
        capture_output=True,
        text=True,
        env={**os.environ, "NODE_PATH": str(modules)},
        timeout=1800,
        check=True,
    )
    reports = {r["file"]: r for r in json.loads(done.stdout)}
    rows: dict[str, list[tuple[bool, float, str]]] = {}
    for c, setting, path in files:
        report = reports[str(path)]
        ours = c.reference(setting)
        if report["errors"] or report["warnings"]:
            rows.setdefault(c.name, []).append((False, float("inf"), (report["messages"] or ["warnings"])[0][:200]))
            continue
        scene: Any = trimesh.load(str(path), force="scene")
        meshes = [g for g in scene.dump() if hasattr(g, "vertices")] if len(scene.geometry) else []
        verts = np.concatenate([np.asarray(m.vertices) for m in meshes]) if meshes else np.zeros((0, 3))
        z_up = verts[:, [0, 2, 1]] * np.array([1.0, -1.0, 1.0]) if len(verts) else verts
        drawn = ours.vertices[np.unique(ours.corners)]  # glTF holds faces: loose points and edges go
        gap = bounds_gap(z_up, drawn)
        # One primitive per part: a vertex two parts share is written once for each; compare positions.
        theirs, mine = len(np.unique(np.round(z_up, 5), axis=0)), len(np.unique(np.round(drawn, 5), axis=0))
        ok = gap <= 1e-5 and theirs == mine
        note = "" if ok else f"bounds {gap:.1e}, vertices {theirs} vs {mine}"
        rows.setdefault(c.name, []).append((ok, gap, note))
    return {name: combine(r) for name, r in rows.items()}


# ── the matrix ───────────────────────────────────────────────────────────────────────────────


def run(
    only: list[str] | None = None, targets: tuple[str, ...] = TARGETS, log: Callable[[str], None] = print
) -> tuple[list[Case], dict[str, dict[str, Cell]], dict[str, float]]:
    cases = []
    for path in corpus():
        if only and path.stem not in only:
            continue
        program = check_source(Source(path.read_text(encoding="utf-8"), path.name))
        cases.append(Case(path, program, settings_for(program)))
    matrix: dict[str, dict[str, Cell]] = {}
    seconds: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="pcg-fidelity-") as tmp_name:
        tmp = pathlib.Path(tmp_name)
        for target in targets:
            start = time.perf_counter()
            log(f"fidelity: {target} ({TOOLS[target]}), {len(cases)} programs × 3 settings …")
            folder = tmp / target
            folder.mkdir()
            if target == "blender":
                matrix[target] = blender_column(cases, "blender", env_python("blender_env.sh"), folder)
            elif target == "infinigen":
                matrix[target] = blender_column(cases, "infinigen", env_python("infinigen_env.sh"), folder)
            elif target == "openscad":
                matrix[target] = openscad_column(cases, folder)
            elif target == "usd":
                matrix[target] = usd_column(cases, folder)
            else:
                matrix[target] = gltf_column(cases, folder)
            seconds[target] = time.perf_counter() - start
    return cases, matrix, seconds


def table(cases: list[Case], matrix: dict[str, dict[str, Cell]], seconds: dict[str, float]) -> str:
    targets = list(matrix)
    lines = ["| program | " + " | ".join(targets) + " |", "|---|" + "---|" * len(targets)]
    for c in cases:
        lines.append(f"| {c.name} | " + " | ".join(matrix[t][c.name].text() for t in targets) + " |")
    totals = []
    for t in targets:
        cells = list(matrix[t].values())
        green = sum(x.status == "pass" for x in cells)
        na = sum(x.status == "n/a" for x in cells)
        totals.append(f"{green}/{len(cells) - na}" + (f" (+{na} n/a)" if na else ""))
    lines.append("| **passed** | " + " | ".join(totals) + " |")
    lines.append("| seconds | " + " | ".join(f"{seconds[t]:.0f}" for t in targets) + " |")
    return "\n".join(lines)


def notes(matrix: dict[str, dict[str, Cell]]) -> list[str]:
    return [
        f"- {name}, {target}: {'refused' if cell.status == 'n/a' else 'FAILED'}: {cell.note}"
        for target, column in matrix.items()
        for name, cell in sorted(column.items())
        if cell.status != "pass"
    ]


def markdown(cases: list[Case], matrix: dict[str, dict[str, Cell]], seconds: dict[str, float]) -> str:
    doc = (__doc__ or "").split("\n\n", 2)[2].strip()
    out = [
        "# Fidelity matrix",
        "",
        "<!-- Written by `python tools/fidelity.py --write docs/fidelity.md`. Do not edit. -->",
        "",
        doc,
        "",
        "Each cell: ✓ or ✗ and the largest deviation measured over the three settings.",
        "",
        table(cases, matrix, seconds),
        "",
        "## Cells that are not green",
        "",
        *(notes(matrix) or ["None."]),
        "",
    ]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    ap.add_argument("--write", metavar="FILE", help="write the matrix as Markdown (docs/fidelity.md)")
    ap.add_argument("--only", nargs="*", help="program names (stems) to run")
    ap.add_argument("--targets", nargs="*", choices=TARGETS, default=list(TARGETS))
    args = ap.parse_args(argv)
    cases, matrix, seconds = run(args.only, tuple(args.targets), log=lambda s: print(s, file=sys.stderr))
    print(table(cases, matrix, seconds))
    for line in notes(matrix):
        print(line)
    if args.write:
        from proc3d.output import write_output

        write_output(args.write, markdown(cases, matrix, seconds))
    return 1 if any(c.status == "fail" for col in matrix.values() for c in col.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
