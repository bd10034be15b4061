"""Benchmark: live-edit latency of the reference evaluator against Blender's on the same graph.

    python tools/bench_edit.py [--edits 30]

For each example the evaluator can compute, and for generated PartNet-style chairs of 25, 100 and
400 cube parts, it measures in one run:
- cold: load/build and first evaluation, up to the vertex array (median of 5 fresh models/objects);
- edit: one float parameter moved, up to the updated vertex array (median of --edits edits).
Blender's side (the bpy wheel, via proc3d/blender_runner.py) does what a viewer does: set the
modifier input, update_tag, evaluate, read the vertices. Ratios are ours / Blender's (< 1: faster).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from proc3d.backends.blender_graph import blender_graph  # noqa: E402
from proc3d.diagnostics import PCGError, Source  # noqa: E402
from proc3d.driver import check_source  # noqa: E402
from proc3d.geometry.evaluate import evaluate  # noqa: E402
from proc3d.geometry.model import Model  # noqa: E402
from proc3d.ir.core import Program  # noqa: E402


def chair(parts: int) -> str:
    """A PartNet-style chair: `parts` boxes, each sized and placed from a few parameters."""
    lines = [
        "in seat_height = 0.45 [0.3, 0.7] @seat",
        "in seat_width = 0.5 [0.3, 0.8] @seat",
        "in leg_size = 0.04 [0.02, 0.08] @legs",
    ]
    names = []
    for i in range(parts):
        x, y = (i % 10) * 0.05, (i // 10) * 0.05
        size = f"(leg_size, seat_width * {0.1 + i % 3 * 0.05:.2f}, seat_height)"
        lines.append(f"part{i} = cube(size={size}) |> T({x:.2f}, {y:.2f}, seat_height / 2)")
        names.append(f"part{i}")
    lines.append(f"out join({', '.join(names)})")
    return "\n".join(lines) + "\n"


def float_param(prog: Program) -> tuple[str, list[float]] | None:
    for p in prog.params:
        if p.type.name == "float" and p.min is not None and p.max is not None:
            lo, hi = float(p.min), float(p.max)
            return p.name, [lo + (hi - lo) * ((k * 7) % 10) / 10 for k in range(1, 31)]
    return None


def ours(prog: Program, param: str, values: list[float]) -> tuple[float, float]:
    colds = []
    for _ in range(5):  # cold: a new model each time; the median of five, as on Blender's side
        t = time.perf_counter()
        model = Model(prog)
        model.mesh()
        colds.append(time.perf_counter() - t)
    cold = statistics.median(colds)
    times = []
    for v in values:
        t = time.perf_counter()
        model.set(**{param: v})
        _ = model.mesh().vertices
        times.append(time.perf_counter() - t)
    return cold, statistics.median(times)


def blender_edits(jobs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Blender's side: for each job ({graph, param, values}), its cold time and its edit times."""
    python = subprocess.run(
        [str(ROOT / "tools" / "blender_env.sh")], capture_output=True, text=True, check=True
    ).stdout.strip()
    with tempfile.TemporaryDirectory() as tmp:
        (pathlib.Path(tmp) / "jobs.json").write_text(json.dumps(jobs))
        subprocess.run(
            [python, str(ROOT / "proc3d" / "blender_runner.py"), "--bench", f"{tmp}/jobs.json", f"{tmp}/out.json"],
            check=True,
            capture_output=True,
        )
        result: list[dict[str, Any]] = json.loads((pathlib.Path(tmp) / "out.json").read_text())
        return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--edits", type=int, default=30)
    args = ap.parse_args()
    cases: list[tuple[str, Program]] = []
    for path in sorted((ROOT / "examples").glob("*.pcg")):
        prog = check_source(Source(path.read_text(), str(path)))
        try:
            evaluate(prog)
        except PCGError:
            continue  # a node the evaluator cannot compute yet (PCG400)
        cases.append((path.stem, prog))
    for n in (25, 100, 400):
        cases.append((f"chair-{n}", check_source(Source(chair(n), f"chair{n}.pcg"))))
    jobs, rows = [], []
    for name, prog in cases:
        fp = float_param(prog)
        if fp is None:
            continue
        param, values = fp
        values = values[: args.edits]
        cold, edit = ours(prog, param, values)
        rows.append((name, param, cold, edit))
        jobs.append({"graph": blender_graph(prog), "param": param, "values": values})
    theirs = blender_edits(jobs)
    head = ("program", "param", "cold ms", "bl cold", "ratio", "edit ms", "bl edit", "ratio")
    print(f"{head[0]:15} {head[1]:14} " + " ".join(f"{h:>8}" for h in head[2:]))
    for (name, param, cold, edit), b in zip(rows, theirs, strict=True):
        bc, be = b["cold"], statistics.median(b["edits"])
        cells = (cold * 1e3, bc * 1e3, cold / bc, edit * 1e3, be * 1e3, edit / be)
        print(f"{name:15} {param:14} " + " ".join(f"{c:8.2f}" for c in cells))


if __name__ == "__main__":
    main()
