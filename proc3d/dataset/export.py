"""The files of OUT, each written whole, in one order whatever engine computed them:

- train.jsonl, test.jsonl: chat messages (system / user / assistant), the format of most
  fine-tuning stacks (Hugging Face TRL's SFTTrainer, Axolotl, LLaMA-Factory, OpenAI's);
- pairs.jsonl: the plain form, one instruction and program a line, with what made it;
- card.md and card.json: counts per category, level and split, the models used, the settings;
- failures.jsonl and duplicates.jsonl: every item left out, with its stage and reason.
"""

from __future__ import annotations

import contextlib
import os
from collections import Counter
from typing import Any

from proc3d.dataset.store import dumps
from proc3d.llm.prompt import INTRO
from proc3d.output import make_folders, output_file

SYSTEM = INTRO  # the short system prompt: a tuned model has learned the functions themselves


def chat_row(pair: dict[str, Any]) -> dict[str, Any]:
    return {
        "id": pair["id"],
        "messages": [
            {"role": "system", "content": SYSTEM},
            {"role": "user", "content": pair["instruction"]},
            {"role": "assistant", "content": pair["program"]},
        ],
    }


def jsonl(rows: list[dict[str, Any]]) -> str:
    return "".join(dumps(r) + "\n" for r in rows)


def write_all(out: str, files: dict[str, str]) -> None:
    """Every file written to a temporary name first, then all renamed, the card last: a stop
    midway leaves the old set or the new one, not a mix (but for the instant of the renames)."""
    make_folders(out)
    with contextlib.ExitStack() as stack:
        for name in reversed(files):  # the stack renames in reverse: the first file entered goes last
            with open(stack.enter_context(output_file(os.path.join(out, name))), "w", encoding="utf-8") as fh:
                fh.write(files[name])


def _items(n: int) -> str:
    return f"{n} item" if n == 1 else f"{n} items"


def card(pairs: list[dict[str, Any]], info: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """The dataset card: its Markdown, and the same counts as JSON."""
    per_category: dict[str, Counter[str]] = {}
    shapes: dict[str, dict[str, set[str]]] = {}
    per_level: dict[str, Counter[str]] = {}
    for p in pairs:
        per_category.setdefault(p["category"], Counter())[p["split"]] += 1
        shapes.setdefault(p["category"], {}).setdefault(p["split"], set()).add(p["shape"])
        per_level.setdefault(p["level"], Counter())[p["split"]] += 1
    counts = {
        "pairs": {"train": sum(p["split"] == "train" for p in pairs), "test": sum(p["split"] == "test" for p in pairs)},
        "categories": {
            c: {
                "train": n["train"],
                "test": n["test"],
                "shapes_train": len(shapes[c].get("train", ())),
                "shapes_test": len(shapes[c].get("test", ())),
            }
            for c, n in sorted(per_category.items())
        },
        "levels": {lv: {"train": n["train"], "test": n["test"]} for lv, n in sorted(per_level.items())},
    }
    data = {**info, "counts": counts}
    md = [
        "# Dataset card",
        "",
        "Instruction–program pairs for PCG, made by `pcgc dataset build` (docs/dataset.md).",
        "",
        "## How it was made",
        "",
        f"- Sources: {info['sources']} ({info['items']} items after sampling {info['samples']}).",
        f"- Kept: {info['kept']} items; {info['duplicates']['exact']} exact and {info['duplicates']['near']} near "
        f"duplicates dropped ({info['near_measure']}); {_items(info['failed_items'])} failed, and "
        f"{info['failed_pairs']} instructions (failures.jsonl).",
        f"- Renders: {info['render']}.",
        f"- Captions: {info['captions']}.",
        f"- Instructions: {info['instructions']}.",
        f"- Split: {info['split']}.",
        "",
        "## Counts (pairs; shapes in brackets)",
        "",
        "| category | train | test |",
        "|---|---|---|",
    ]
    for c, n in counts["categories"].items():
        shown = c.replace("|", "\\|")  # a label from the data must not break the table
        md.append(f"| {shown} | {n['train']} ({n['shapes_train']}) | {n['test']} ({n['shapes_test']}) |")
    md.append(f"| **all** | **{counts['pairs']['train']}** | **{counts['pairs']['test']}** |")
    md += ["", "| level | train | test |", "|---|---|---|"]
    md += [f"| {lv} | {n['train']} | {n['test']} |" for lv, n in counts["levels"].items()]
    md += [
        "",
        "## Files",
        "",
        "- `train.jsonl`, `test.jsonl`: chat messages (system / user / assistant), one pair a line.",
        "- `pairs.jsonl`: instruction, program, level, split, category, caption and their sources, the image.",
        "- `failures.jsonl`, `duplicates.jsonl`: items left out, with their stage and reason.",
        "- `cache/`: every stage's results by content hash; a rerun computes only what is missing.",
        "",
    ]
    return "\n".join(md), data
