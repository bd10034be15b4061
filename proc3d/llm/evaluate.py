"""`pcgc eval-llm PROMPTS... --out report/`: the paper's metrics for generation, per prompt and overall.

For each prompt and decoding mode: compiled on the first try and after repair, repair rounds, the
program's length in o200k tokens (GPT-4o's tokenizer), the tokens the server generated, the time,
and the Chamfer distance to the nearest reference program of the example store (similarity.py).
The report folder gets:
- results.jsonl: one row per (prompt, mode), written as each finishes, so a stopped run resumes;
- programs/MODE/NNN.pcg: every generated program;
- summary.md: the table per split and mode;
- compile_rate.png, tokens.png, chamfer.png: the plots (matplotlib);
- tiles_MODE.png: rendered tiles of the first compiled programs (Blender), unless --no-render.

A prompt file has one prompt per line; blank lines and `#` lines are skipped, and a `# name` line
before a group names the category of the prompts under it. The file's stem names the split.
"""

from __future__ import annotations

import json
import pathlib
import sys
import threading
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

from proc3d.llm.generate import Generator, Result
from proc3d.output import make_folders, output_file, write_output


@dataclass(frozen=True)
class Prompt:
    split: str
    category: str
    index: int
    text: str

    @property
    def key(self) -> str:
        return f"{self.split}/{self.index:03d}"


def read_prompts(paths: Iterable[str]) -> list[Prompt]:
    out = []
    for path in paths:
        split = pathlib.Path(path).stem
        category, n = split, 0
        for line in pathlib.Path(path).read_text(encoding="utf-8").splitlines():
            text = line.strip()
            if not text:
                continue
            if text.startswith("#"):
                words = text.lstrip("# ").strip()
                if words and len(words.split()) <= 3:  # a group header, not the file's prose
                    category = words
                continue
            n += 1
            out.append(Prompt(split, category, n, text))
    return out


def references(store_examples: Iterable[Any]) -> dict[str, Any]:
    from proc3d.diagnostics import PCGError
    from proc3d.llm.similarity import surface_samples
    from proc3d.optional import require

    # Here, not in the loop: below, a PCGError means "this program has no surface", and a missing
    # trimesh (PCG331) would silently leave every row without its Chamfer distance.
    require("trimesh", "the Chamfer distance of eval-llm")
    out = {}
    for e in store_examples:
        try:
            pts = surface_samples(e.program)
        except PCGError:
            continue
        if pts is not None:
            out[e.id] = pts
    return out


def measure(
    result: Result, prompt: Prompt, refs: dict[str, Any], count_tokens: Callable[[str], int] | None
) -> dict[str, Any]:
    from proc3d.diagnostics import PCGError
    from proc3d.llm.similarity import nearest, surface_samples

    row: dict[str, Any] = {
        "key": prompt.key,
        "split": prompt.split,
        "category": prompt.category,
        "prompt": prompt.text,
        "mode": result.mode,
        "ok_first": result.first_ok,
        "ok": result.ok,
        "repairs": result.repairs,
        "requests": len(result.rounds),
        "dropped_lines": result.dropped_lines,
        "tokens_o200k": count_tokens(result.program) if count_tokens else None,
        "server_tokens": result.tokens,
        "seconds": round(result.seconds, 2),
        "examples": result.examples,
        "nearest": None,
        "chamfer": None,
        "rounds": [
            {
                "kind": r.kind,
                "ok": r.ok,
                "tokens": r.tokens,
                "seconds": round(r.seconds, 2),
                "cut": r.cut,
                "diagnostics": r.diagnostics,
            }
            for r in result.rounds
        ],
    }
    if result.ok:
        try:
            pts = surface_samples(result.program)
        except PCGError:
            pts = None
        if pts is not None:
            name, dist = nearest(pts, refs)
            row["nearest"], row["chamfer"] = name, round(dist, 5)
    return row


class Progress:
    def __init__(self, total: int) -> None:
        self.total, self.done, self.ok, self.start = total, 0, 0, time.monotonic()
        self.lock = threading.Lock()

    def step(self, ok: bool) -> None:
        with self.lock:
            self.done += 1
            self.ok += ok
            tty = sys.stderr.isatty()
            if tty or self.done % 10 == 0 or self.done == self.total:
                width = 30
                filled = width * self.done // max(self.total, 1)
                per = (time.monotonic() - self.start) / self.done
                bar = f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total}"
                bar += f"  {self.ok} compiled  {per:.1f} s each"
                print(("\r" + bar) if tty else bar, end="" if tty else "\n", file=sys.stderr)


def run(
    generator: Generator,
    prompts: list[Prompt],
    modes: list[str],
    out: pathlib.Path,
    jobs: int = 1,
    render_tiles: bool = True,
) -> dict[str, Any]:
    from proc3d.extract.dataset import token_counter
    from proc3d.llm.store import NOT_EXAMPLES

    make_folders(str(out))
    results_path = out / "results.jsonl"
    done: dict[tuple[str, str], dict[str, Any]] = {}
    if results_path.exists():  # resume: what an earlier run finished is kept
        for line in results_path.read_text(encoding="utf-8").splitlines():
            if line.strip():
                row = json.loads(line)
                done[row["key"], row["mode"]] = row
    refs = references(e for e in generator.store.examples if e.id not in NOT_EXAMPLES)
    count = token_counter()
    todo = [(p, m) for m in modes for p in prompts if (p.key, m) not in done]
    progress = Progress(len(todo))
    lock = threading.Lock()

    def one(item: tuple[Prompt, str]) -> None:
        prompt, mode = item
        result = generator.generate(prompt.text, mode)
        row = measure(result, prompt, refs, count)
        folder = out / "programs" / mode
        make_folders(str(folder))
        write_output(str(folder / f"{prompt.split}-{prompt.index:03d}.pcg"), result.program)
        with lock:
            done[prompt.key, mode] = row
            with results_path.open("a", encoding="utf-8") as fh:
                fh.write(json.dumps(row, sort_keys=True) + "\n")
        progress.step(result.ok)

    if jobs <= 1:
        for item in todo:
            one(item)
    else:
        with ThreadPoolExecutor(jobs) as pool:
            list(pool.map(one, todo))
    if todo and sys.stderr.isatty():
        print(file=sys.stderr)
    rows = sorted(done.values(), key=lambda r: (r["mode"], r["key"]))
    write_output(str(results_path), "".join(json.dumps(r, sort_keys=True) + "\n" for r in rows))
    summary = summarize(rows)
    write_output(str(out / "summary.md"), summary_markdown(summary))
    plot(summary, rows, out)
    if render_tiles:
        tiles(rows, out)
    return summary


def summarize(rows: list[dict[str, Any]]) -> dict[str, Any]:
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["split"], r["mode"]), []).append(r)
        groups.setdefault(("all", r["mode"]), []).append(r)
    table = []
    for (split, mode), rs in sorted(groups.items()):
        n = len(rs)

        def mean(field: str, rs: list[dict[str, Any]] = rs) -> float | None:
            xs = [r[field] for r in rs if r.get(field) is not None]
            return round(sum(xs) / len(xs), 4) if xs else None

        table.append(
            {
                "split": split,
                "mode": mode,
                "prompts": n,
                "compiled_first": sum(r["ok_first"] for r in rs) / n,
                "compiled": sum(r["ok"] for r in rs) / n,
                "repairs": mean("repairs"),
                "tokens_o200k": mean("tokens_o200k"),
                "seconds": mean("seconds"),
                "chamfer": mean("chamfer"),
            }
        )
    return {"table": table}


def summary_markdown(summary: dict[str, Any]) -> str:
    head = (
        "| split | mode | prompts | compiled, first try | compiled, after repair | repair rounds "
        "| tokens (o200k) | seconds | Chamfer to nearest |\n"
    )
    head += "|---|---|---|---|---|---|---|---|---|\n"
    body = "".join(
        f"| {t['split']} | {t['mode']} | {t['prompts']} "
        f"| {100 * t['compiled_first']:.1f}% | {100 * t['compiled']:.1f}% "
        f"| {_fmt(t['repairs'])} | {_fmt(t['tokens_o200k'], 0)} | {_fmt(t['seconds'], 1)} | {_fmt(t['chamfer'], 3)} |\n"
        for t in summary["table"]
    )
    return "# pcgc eval-llm\n\nMeans are per prompt; Chamfer is over the programs that compiled.\n\n" + head + body


def _fmt(x: float | None, digits: int = 2) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def plot(summary: dict[str, Any], rows: list[dict[str, Any]], out: pathlib.Path) -> None:
    from proc3d.optional import require

    require("matplotlib", "the eval-llm plots").use("Agg")  # before pyplot: no display here
    plt = require("matplotlib.pyplot", "the eval-llm plots")

    table = [t for t in summary["table"] if t["split"] != "all"]
    labels = [f"{t['split']}\n{t['mode']}" for t in table]
    fig, ax = plt.subplots(figsize=(max(6, 1.6 * len(table)), 4))
    xs = range(len(table))
    ax.bar([x - 0.2 for x in xs], [100 * t["compiled_first"] for t in table], 0.4, label="first try")
    ax.bar([x + 0.2 for x in xs], [100 * t["compiled"] for t in table], 0.4, label="after repair")
    ax.set_xticks(list(xs), labels)
    ax.set_ylabel("compiled (%)")
    ax.set_ylim(0, 105)
    ax.legend()
    fig.tight_layout()
    with output_file(str(out / "compile_rate.png"), ".png") as png:
        fig.savefig(png, dpi=100, metadata={"Software": None})
    plt.close(fig)
    for field, name, xlabel in (
        ("tokens_o200k", "tokens.png", "program tokens (o200k)"),
        ("chamfer", "chamfer.png", "Chamfer to nearest reference"),
    ):
        fig, ax = plt.subplots(figsize=(6, 4))
        for mode in sorted({r["mode"] for r in rows}):
            xs2 = [r[field] for r in rows if r["mode"] == mode and r.get(field) is not None]
            if xs2:
                ax.hist(xs2, bins=20, alpha=0.6, label=mode)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("programs")
        ax.legend()
        fig.tight_layout()
        with output_file(str(out / name), ".png") as png:
            fig.savefig(png, dpi=100, metadata={"Software": None})
        plt.close(fig)


def tiles(rows: list[dict[str, Any]], out: pathlib.Path, count: int = 12) -> None:
    """One gallery per mode: a tile for each of the first `count` programs that compiled."""
    from proc3d.diagnostics import PCGError, Source
    from proc3d.driver import check_source
    from proc3d.render import render

    for mode in sorted({r["mode"] for r in rows}):
        picked = [r for r in rows if r["mode"] == mode and r["ok"] and r.get("chamfer") is not None][:count]
        programs = []
        for r in picked:
            split, index = r["key"].split("/")
            text = (out / "programs" / mode / f"{split}-{index}.pcg").read_text(encoding="utf-8")
            programs.append(check_source(Source(text, f"{split}-{index}.pcg")))
        if programs:
            try:
                render(programs[0], str(out / f"tiles_{mode}.png"), size=(256, 256), more=tuple(programs[1:]))
            except (PCGError, OSError) as err:
                print(f"tiles for {mode} not rendered: {err}", file=sys.stderr)
