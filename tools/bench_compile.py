"""Benchmark: parse + lower + passes on generated programs of 100, 1,000 and 10,000 nodes.

    python tools/bench_compile.py [--sizes 100 1000 10000] [--repeat 5]

A generated program looks like a PartNet-style assembly: a few parameters, then one node per line
(boxes and cylinders placed with T/R/S, a little arithmetic on the parameters), joined in groups of
ten and then all together. "Nodes" counts the node lines. Each stage is timed separately; the
report gives the median of `--repeat` runs in milliseconds and, as the baseline measured in the
same run, the ratio of each size's total to the previous size's (≈10 means linear growth).
"""

from __future__ import annotations

import argparse
import gc
import pathlib
import statistics
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from proc3d.diagnostics import Source  # noqa: E402
from proc3d.driver import gc_paused  # noqa: E402
from proc3d.ir.lower import lower  # noqa: E402
from proc3d.ir.passes import run_pipeline  # noqa: E402
from proc3d.lang.parser import parse  # noqa: E402
from proc3d.lang.statements import forget  # noqa: E402


def generate(n: int) -> str:
    lines = [
        "# generated benchmark program",
        "in width = 1.0 [0.1, 5] @body",
        "in height = 2.0 [0.1, 5] @body",
        "in leg_radius = 0.05 [0.01, 0.5] @legs",
        "in count = 4 [1, 64] @legs",
        "in spin = 15.0 [0, 360] @body",
    ]
    made: list[str] = []
    groups: list[str] = []
    i = 0
    while i < n:
        k = i % 4
        if k == 0:
            lines.append(
                f"p{i} = cube(size=(width * {1 + i % 7}, 0.1, height / {2 + i % 3})) |> T({i % 13}, 0, {i % 5})"
            )
        elif k == 1:
            lines.append(f"p{i} = cylinder(radius=leg_radius, depth=height, vertices=count * 8) |> R(0, 0, spin + {i})")
        elif k == 2:
            lines.append(f"p{i} = S(p{i - 2}, 1, {1 + i % 3}, 1) |> T(width * 0.5, {i % 11}, 0)")
        else:
            lines.append(f"p{i} = switch(width > {i % 3}, p{i - 1}, p{i - 3})")
        made.append(f"p{i}")
        i += 1
        if len(made) == 9 and i < n:
            lines.append(f"g{i} = join({', '.join(made)})")
            groups.append(f"g{i}")
            made = []
            i += 1
    lines.append(f"out join({', '.join(groups + made)})")
    return "\n".join(lines) + "\n"


def measure(text: str, repeat: int) -> dict[str, float]:
    stages: dict[str, list[float]] = {"parse": [], "lower": [], "passes": [], "total": []}
    for _ in range(repeat):
        forget()  # a cold parse each time: the parser remembers statements it has seen (statements.py)
        src = Source(text, "bench.pcg")
        with gc_paused():  # as the driver does (proc3d/driver.py says why)
            t0 = time.perf_counter()
            # parse, not parse_source: 10,000 nodes is over the 96 KiB source limit, and this
            # measures how the front end grows, not what it admits.
            module = parse(src.text, src.filename)
            t1 = time.perf_counter()
            program, _ = lower(module, src)
            t2 = time.perf_counter()
            run_pipeline(program)
            t3 = time.perf_counter()
        del module, program
        gc.collect()
        for k, v in (("parse", t1 - t0), ("lower", t2 - t1), ("passes", t3 - t2), ("total", t3 - t0)):
            stages[k].append(v * 1000)
    return {k: statistics.median(v) for k, v in stages.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 1000, 10000])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    parse("out cube()\n", "warm.pcg")  # build (or load) the parser tables once
    print(f"{'nodes':>7} {'parse ms':>10} {'lower ms':>10} {'passes ms':>10} {'total ms':>10} {'ratio':>7}")
    prev: float | None = None
    for n in args.sizes:
        r = measure(generate(n), args.repeat)
        ratio = f"{r['total'] / prev:.1f}" if prev else "-"
        print(f"{n:>7} {r['parse']:>10.1f} {r['lower']:>10.1f} {r['passes']:>10.1f} {r['total']:>10.1f} {ratio:>7}")
        prev = r["total"]


if __name__ == "__main__":
    main()
