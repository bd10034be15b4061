"""Extraction throughput: StructureNet JSON hierarchies per second per core, through `pcgc extract`'s
batch (read, build, write), with -j 1 and -j 2 on the same inputs, in both styles; the exact style
is the baseline the compact style's ratio is measured against, in the same run.

    python tools/bench_extract.py [N]

Three sets of N inputs, written to a temporary folder first (the timing covers the batch only):
copies of the real StructureNet chair (6 boxes, 13 nodes, with symmetry edges), assembled
furniture of the five categories (proc3d/extract/furniture.py), and random hierarchies from
PartNet's label list (tests/extract_data.py), bushier than real ones.
"""

from __future__ import annotations

import pathlib
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))


def main(argv: list[str]) -> int:
    import json

    from extract_data import DATA, hierarchy

    from proc3d.extract.batch import run_batch
    from proc3d.extract.furniture import CATEGORIES, generate

    n = int(argv[0]) if argv else 2000
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = pathlib.Path(tmp_name)
        sets = {"real": [(DATA / "example_boxshape.json").read_text()]}
        sets["furniture"] = [json.dumps(generate(c, seed)) for seed in range(10) for c in CATEGORIES]
        sets["random"] = [json.dumps(hierarchy("Chair", seed)) for seed in range(50)]
        for kind, shapes in sets.items():
            src = tmp / kind
            src.mkdir()
            for i in range(n):
                (src / f"chair{i:05d}.json").write_text(shapes[i % len(shapes)])
            boxes = sum(s.count('"box"') for s in shapes) / len(shapes)
            print(f"{n} {kind} StructureNet hierarchies, {boxes:.0f} boxes each on average")
            for jobs in (1, 2):
                rates = {}
                for style in ("exact", "compact"):
                    out = tmp / f"{kind}-{style}-out{jobs}"
                    start = time.perf_counter()
                    outcomes = run_batch(src, out, jobs, style=style)
                    seconds = time.perf_counter() - start
                    ok = sum(o.status == "written" for o in outcomes)
                    rates[style] = rate = ok / seconds
                    print(
                        f"  -j {jobs} {style:7}: {ok} written in {seconds:.2f} s: {rate:.0f} shapes/s,"
                        f" {rate / jobs:.0f} per core"
                    )
                print(f"  -j {jobs} compact / exact: {rates['compact'] / rates['exact']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
