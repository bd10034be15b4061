"""Benchmark: the largest programs the default budget admits, through check, the model and every target.

    python tools/bench_budget.py [--targets stl,gltf,...] [--only NAME] [--markdown]

Each program is at the edge of the evaluator's budget (proc3d.geometry.budget: 250,000 vertices
and faces held by all node outputs) or of the source limit (96 KiB), built the way a hostile or
careless program would reach it: one huge primitive, many parts joined, instancing, booleans,
sweeps, a long file. Each (program, target) runs in a fresh process, so the peak resident memory
(ru_maxrss) and the wall time are that one compile's. A program over the budget must be refused
(PCG400) before it allocates: the `refused` rows show how fast and how small that is.

The claim these figures back (docs/benchmarks.md, "Budgets"): every admitted program stays under
2 GB in every target, and `pcgc check` of any input up to the file limit takes under 2 s.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
TARGETS = ("check", "model", "ir", "blender", "infinigen", "openscad", "usd", "gltf", "glb", "obj", "stl", "ply")


def programs() -> dict[str, str]:
    """Programs at the budget's edge (admitted, each within a few % of 250,000 vertices or faces in
    all its node outputs) and just over it (refused), then the longest admitted source."""

    def join_of(copies: int, part: str) -> str:
        return f"g = {part}\nout join(" + ", ".join(f"g |> T({i}, 0, 0)" for i in range(copies)) + ")\n"

    out = {
        "grid_245k": "out grid(size_x=2, size_y=2, vertices_x=490, vertices_y=500)\n",
        "cylinder_241k": "out cylinder(vertices=1000, side_segments=238)\n",
        "uv_sphere_245k": "out uv_sphere(segments=500, rings=490)\n",
        "ico_sphere_7": "in k = 5 [1, 8]\nout ico_sphere(subdivisions=k + 2)\n",  # 40,962 vertices, 81,920 faces
        "joined_grids_12x10k": join_of(12, "grid(vertices_x=100, vertices_y=100)"),
        "array_450_cubes": "out array(cube(vertices_x=10, vertices_y=10, vertices_z=10), 450, (1, 0, 0))\n",
        "sweep_240k": "out curve_to_mesh(curve_circle(resolution=490), curve_circle(radius=0.1, resolution=490))\n",
        "boolean_40k": "out difference(uv_sphere(segments=200, rings=200), cube(size=1.2) |> T(0.8, 0, 0))\n",
        "extrude_grid_40k": "out grid(vertices_x=200, vertices_y=200) |> extrude(0.1)\n",
        "mirror_chain_230k": "g = grid(vertices_x=100, vertices_y=100) |> T(1, 0, 0)\n"
        'a = mirror(g, axis="x")\nb = mirror(a, axis="y")\nout mirror(b, axis="z")\n',
        "refused_grid_25M": "out grid(vertices_x=5000, vertices_y=5000)\n",
        "refused_ico_sphere_8": "in k = 6 [1, 8]\nout ico_sphere(subdivisions=k + 2)\n",  # 327,680 faces
        "refused_joins_12x40k": join_of(12, "grid(vertices_x=200, vertices_y=200)"),
    }
    parts: list[str] = []
    while sum(len(part) for part in parts) < 84 * 1024:  # with its join line, just under 96 KiB
        n = len(parts)
        parts.append(f"p{n} = cube(size=({n % 7} * 0.1 + 0.1, 0.2, 0.3)) |> T({n % 11}, {n % 13}, {n % 5})\n")
    out["file_95KiB_parts"] = "".join(parts) + "out join(" + ", ".join(f"p{i}" for i in range(len(parts))) + ")\n"
    return out


CHILD = r"""
import json, resource, sys, time
sys.path.insert(0, sys.argv[1])
from proc3d.diagnostics import PCGError, Source
from proc3d.driver import check_source, compile_program
from proc3d.geometry.model import Model
text = open(sys.argv[2], encoding="utf-8").read()
target = sys.argv[3]
start = time.perf_counter()
try:
    source = Source(text, "bench.pcg")
    if target == "check":
        check_source(source)
        size = 0
    elif target == "model":
        size = len(Model(check_source(source)).mesh().vertices)
    else:
        size = len(compile_program(source, target)[1])
    status = "ok"
except PCGError as err:
    status, size = ",".join(err.codes), 0
seconds = time.perf_counter() - start
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"status": status, "seconds": seconds, "peak_mb": peak, "size": size}))
"""


def measure(text: str, target: str) -> dict[str, object]:
    with tempfile.NamedTemporaryFile("w", suffix=".pcg", delete=False) as fh:
        fh.write(text)
    run = subprocess.run(
        [sys.executable, "-c", CHILD, str(ROOT), fh.name, target], capture_output=True, text=True, timeout=600
    )
    pathlib.Path(fh.name).unlink()
    if run.returncode != 0:
        return {"status": "CRASH", "seconds": 0.0, "peak_mb": 0.0, "size": 0, "error": run.stderr[-500:]}
    row: dict[str, object] = json.loads(run.stdout.strip().splitlines()[-1])
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--targets", default=",".join(TARGETS))
    ap.add_argument("--only", help="run only programs whose name contains this")
    ap.add_argument("--markdown", action="store_true", help="print a markdown table at the end")
    args = ap.parse_args()
    rows = []
    for name, text in programs().items():
        if args.only and args.only not in name:
            continue
        for target in args.targets.split(","):
            row = measure(text, target)
            rows.append((name, target, row))
            print(
                f"{name:24} {target:9} {row['status']:8} {float(row['seconds']):7.2f} s  "  # type: ignore[arg-type]
                f"{float(row['peak_mb']):7.0f} MB",  # type: ignore[arg-type]
                flush=True,
            )
    worst_mb = max(float(r["peak_mb"]) for _, _, r in rows)  # type: ignore[arg-type]
    worst_s = max(float(r["seconds"]) for _, _, r in rows)  # type: ignore[arg-type]
    print(f"\npeak memory, worst case: {worst_mb:.0f} MB; slowest: {worst_s:.2f} s")
    if args.markdown:
        print("\n| program | target | result | seconds | peak MB |\n|---|---|---|---:|---:|")
        for name, target, r in rows:
            print(f"| {name} | {target} | {r['status']} | {float(r['seconds']):.2f} | {float(r['peak_mb']):.0f} |")  # type: ignore[arg-type]
    return 0


if __name__ == "__main__":
    sys.exit(main())
