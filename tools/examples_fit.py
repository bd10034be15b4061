"""How many BM25-retrieved examples fit in the prompt, per k, without running a model.

    python tools/examples_fit.py [--shapes N] prompts/*.txt

For every prompt and k in 1, 5, 10, 20: the examples the generator retrieves and those that fit,
under the API models' 14,000-character cap and under the embedded model's 8k-token window. Three
stores: the golden corpus alone, and with N generated furniture shapes per category extracted in
the exact style and in the compact style (proc3d/extract/furniture.py), as `pcgc dataset` pairs.
Prints a Markdown table (docs/llm.md quotes it).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import tempfile
from dataclasses import dataclass

ROOT = pathlib.Path(__file__).resolve().parent.parent
KS = (1, 5, 10, 20)


@dataclass
class _Endpoint:
    context: int | None


@dataclass
class _Client:
    endpoint: _Endpoint


def _store_file(tmp: pathlib.Path, style: str, shapes: int) -> str:
    from proc3d.extract import build, load
    from proc3d.extract.furniture import CATEGORIES, generate

    rows = []
    for category in CATEGORIES:
        for seed in range(shapes):
            path = tmp / f"{category}{seed}.json"
            path.write_text(json.dumps(generate(category, seed)))
            e = build(load(path), f"{category.lower()}_{seed}", style=style)
            rows.append(
                {"id": f"{style}_{category}_{seed}", "instruction": f"A {category.lower()}.", "program": e.text}
            )
    out = tmp / f"{style}.jsonl"
    out.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return str(out)


def main(argv: list[str]) -> int:
    from proc3d.llm.evaluate import read_prompts
    from proc3d.llm.generate import Generator
    from proc3d.llm.store import Store

    ap = argparse.ArgumentParser()
    ap.add_argument("prompts", nargs="+")
    ap.add_argument("--shapes", type=int, default=20, help="generated shapes per category in the extracted stores")
    args = ap.parse_args(argv)
    prompts = read_prompts(args.prompts)
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = pathlib.Path(tmp_name)
        stores = {
            "golden corpus": Store.default(),
            "+ exact extracted": Store.default([_store_file(tmp, "exact", args.shapes)]),
            "+ compact extracted": Store.default([_store_file(tmp, "compact", args.shapes)]),
        }
        print(f"{len(prompts)} prompts; examples that fit, mean (min-max), per k\n")
        print("| store | window | " + " | ".join(f"k = {k}" for k in KS) + " |")
        print("|---|---|" + "---|" * len(KS))
        for name, store in stores.items():
            for window, shown in ((None, "14,000 characters"), (8192, "8k tokens (embedded)")):
                gen = Generator(_Client(_Endpoint(window)), store)  # type: ignore[arg-type]
                cells = []
                for k in KS:
                    fitted = [len(gen.retrieve_and_fit(q.text, k=k)[1]) for q in prompts]
                    cells.append(f"{sum(fitted) / len(fitted):.1f} ({min(fitted)}-{max(fitted)})")
                print(f"| {name} | {shown} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main(sys.argv[1:]))
