"""`pcgc dataset build` throughput per stage, the local engine against Ray on the same inputs in
the same run, and a projection for the Proc3D paper's scale built on the per-item costs measured.

    python tools/bench_dataset.py [SHAPES] [RENDERED] [-j N]

SHAPES assembled furniture shapes (proc3d/extract/furniture.py, five categories) go through the
source and validate stages; RENDERED of them (default 16) are rendered too, 2×2 views of 256 px,
as the default. Each engine starts from an empty store, so everything is computed; Ray's start-up
(ray.init) is timed apart from the stages. Captions and instructions come from the describer and
templates (they cost nothing here): their cost on a cluster is an endpoint's, which the projection
takes as stated assumptions, not measurements.
"""

from __future__ import annotations

import json
import pathlib
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent

PAPER_SHAPES = 21_000
PAPER_PAIRS = 63_000
CAPTION_S = 3.0  # assumed: a 7B vision model (LLaVA) on one GPU, one request at a time
INSTRUCT_S = 1.0  # assumed: a 8B text model (LLaMA-3) on one GPU, ~60 tokens out
IN_FLIGHT = 4  # requests in flight per GPU server (vLLM batches them; llama.cpp with -np 4)


def run(engine: str, src: pathlib.Path, out: pathlib.Path, jobs: int, render: bool) -> dict[str, float]:
    from proc3d.dataset.engines import make_engine
    from proc3d.dataset.pipeline import Config, Run

    start = time.perf_counter()
    runner = make_engine(engine, jobs, None)
    started = time.perf_counter() - start
    try:
        r = Run(Config(sources=[str(src)], out=str(out), render=render), runner)
        r.build()
    finally:
        runner.close()
    st = r.stats
    out_rates = {"start": started}
    for stage in ("source", "validate", "render"):
        if st[stage].done:
            out_rates[stage] = st[stage].done / st[stage].seconds
            out_rates[stage + "_n"] = st[stage].done
    return out_rates


def main(argv: list[str]) -> int:
    from proc3d.extract.furniture import CATEGORIES, generate

    jobs = 2
    if "-j" in argv:
        i = argv.index("-j")
        jobs = int(argv[i + 1])
        argv = argv[:i] + argv[i + 2 :]
    shapes = int(argv[0]) if argv else 200
    rendered = int(argv[1]) if len(argv) > 1 else 16
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = pathlib.Path(tmp_name)
        many, few = tmp / "many", tmp / "few"
        many.mkdir()
        few.mkdir()
        for n in range(shapes):
            cat = CATEGORIES[n % len(CATEGORIES)]
            text = json.dumps(generate(cat, n // len(CATEGORIES)))
            (many / f"{cat.lower()}_{n}.json").write_text(text)
            if n < rendered:
                (few / f"{cat.lower()}_{n}.json").write_text(text)
        rates = {}
        for engine in ("local", "ray"):
            a = run(engine, many, tmp / f"{engine}-many", jobs, render=False)
            b = run(engine, few, tmp / f"{engine}-few", jobs, render=True)
            rates[engine] = {**a, "render": b["render"], "render_n": b["render_n"], "start_render": b["start"]}
    print(f"# pcgc dataset build, {shapes} furniture shapes ({rendered} rendered), -j {jobs}, 2 cores\n")
    print("| stage | local (shapes/s) | Ray (shapes/s) | Ray / local |")
    print("|---|---|---|---|")
    for stage in ("source", "validate", "render"):
        lo, ra = rates["local"][stage], rates["ray"][stage]
        print(f"| {stage} | {lo:.2f} | {ra:.2f} | {ra / lo:.2f} |")
    print(f"| engine start | {rates['local']['start']:.2f} s | {rates['ray']['start']:.2f} s (ray.init) | |")
    # Per-item costs in core-seconds: the slower engine's rate, times the workers it ran on.
    cost = {s: jobs / min(rates["local"][s], rates["ray"][s]) for s in ("source", "validate", "render")}
    cpu_item = sum(cost.values())
    print("\nPer-item costs (core-seconds, the slower engine): " + ", ".join(f"{s} {c:.3f}" for s, c in cost.items()))
    print(
        f"Assumed endpoint costs: caption {CAPTION_S:g} s, instruction {INSTRUCT_S:g} s, {IN_FLIGHT} in flight a GPU.\n"
    )
    print(f"## Projection: {PAPER_SHAPES:,} shapes, {PAPER_PAIRS:,} pairs\n")
    print("| CPU workers | GPU servers | source, validate, render | captions | instructions | total (stages in turn) |")
    print("|---|---|---|---|---|---|")
    for cpus, gpus in ((2, 1), (16, 2), (64, 8), (256, 32)):
        cpu_h = PAPER_SHAPES * cpu_item / cpus / 3600
        cap_h = PAPER_SHAPES * CAPTION_S / (gpus * IN_FLIGHT) / 3600
        ins_h = PAPER_PAIRS * INSTRUCT_S / (gpus * IN_FLIGHT) / 3600
        print(f"| {cpus} | {gpus} | {cpu_h:.1f} h | {cap_h:.1f} h | {ins_h:.1f} h | {cpu_h + cap_h + ins_h:.1f} h |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
