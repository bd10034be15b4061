"""`pcgc dataset`: instruction–program pairs as JSONL, for fine-tuning and for the example store
that LLM generation retrieves from.

    pcgc dataset PROGRAMS... [--captions FILE] -o pairs.jsonl

PROGRAMS are .pcg files or folders of them (extracted programs, the golden corpus). The captions
file, optional, gives instructions per program id (the file's stem): a JSON object
`{"id": ["caption", ...]}` or JSONL lines `{"id": ..., "captions": [...]}` (or `"caption"`).
Each caption makes one pair; a program without one gets an instruction written from its part
labels ("A chair with chair back, chair seat and chair base.").

Every line is one JSON object with these fields:
- `id`: the program's id (file stem), then `#k` for its k-th caption;
- `instruction`: the caption, or the instruction written from the labels;
- `instruction_source`: "caption" or "labels";
- `program`: the PCG text, exactly as in the file;
- `category`: the root label (the program's name for hand-written programs);
- `parts`: the part names (groups of parameters, in order);
- `params`: the number of exposed parameters;
- `tokens`: the program's length in o200k tokens (GPT-4o's tokenizer) when tiktoken can load it
  offline, else null;
- `source`: the .pcg file's path as given.

Lines are sorted by id, so the same inputs give the same file. Programs that do not compile are
skipped and reported; nothing is written unless every line is ready (the file is written whole).
"""

from __future__ import annotations

import json
import os
import pathlib
from collections.abc import Callable
from typing import Any


def load_captions(path: str) -> dict[str, list[str]]:
    text = pathlib.Path(path).read_text(encoding="utf-8")
    try:
        data = json.loads(text)
        if isinstance(data, dict) and "id" not in data:  # a mapping; one JSONL row is an object too
            return {str(k): [str(c) for c in (v if isinstance(v, list) else [v])] for k, v in data.items()}
    except json.JSONDecodeError:
        pass
    out: dict[str, list[str]] = {}
    for n, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
            caps = row.get("captions", row.get("caption", []))
            out.setdefault(str(row["id"]), []).extend(str(c) for c in (caps if isinstance(caps, list) else [caps]))
        except (json.JSONDecodeError, KeyError, AttributeError):
            raise ValueError(f"{path}:{n}: expected a JSON object with 'id' and 'captions'") from None
    return out


def token_counter() -> Callable[[str], int] | None:
    """o200k token counts, from the tiktoken files on disk (TIKTOKEN_CACHE_DIR), or None offline."""
    shared = pathlib.Path(__file__).resolve().parents[3] / "shared" / "data" / "tiktoken-cache"
    if shared.is_dir():  # the workspace's copy of the BPE file: no network needed
        os.environ.setdefault("TIKTOKEN_CACHE_DIR", str(shared))
    try:
        import tiktoken

        enc = tiktoken.get_encoding("o200k_base")
    except Exception:  # no tiktoken, or no cached file and no network
        return None
    return lambda s: len(enc.encode(s))


def describe(category: str, parts: list[str]) -> str:
    words = [p.replace("_", " ") for p in parts[:4]]
    thing = category.replace("_", " ")
    article = "An" if thing[:1].lower() in "aeiou" else "A"
    if not words:
        return f"{article} {thing}."
    listed = words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]
    return f"{article} {thing} with {listed}."


def collect(paths: list[str]) -> list[pathlib.Path]:
    out: list[pathlib.Path] = []
    for p in map(pathlib.Path, paths):
        out += sorted(p.rglob("*.pcg")) if p.is_dir() else [p]
    return out


def pairs(programs: list[pathlib.Path], captions: dict[str, list[str]]) -> tuple[list[dict[str, Any]], list[str]]:
    from proc3d.diagnostics import PCGError, Source
    from proc3d.driver import check_source

    count = token_counter()
    rows: list[dict[str, Any]] = []
    skipped: list[str] = []
    for path in programs:
        text = path.read_text(encoding="utf-8")
        try:
            program = check_source(Source(text, path.name))
        except PCGError as err:
            skipped.append(f"{path}: {err.diagnostics[0].code} {err.diagnostics[0].message}")
            continue
        groups = list(dict.fromkeys(p.group for p in program.params if p.group and p.group != "shape"))
        category = _category(program, text)
        out_line = next((line for line in reversed(text.splitlines()) if line.startswith("out ")), "")
        extracted = "extracted by pcgc extract" in text.split("\n", 1)[0]
        top = [g for g in groups if f"{g}_on" in out_line] if extracted else groups
        base = {
            "program": text,
            "category": category,
            "parts": groups,
            "params": len(program.params),
            "tokens": count(text) if count else None,
            "source": str(path),
        }
        caps = captions.get(path.stem, [])
        if caps:
            rows += [
                {"id": f"{path.stem}#{k}", "instruction": c, "instruction_source": "caption", **base}
                for k, c in enumerate(caps)
            ]
        else:
            rows.append(
                {"id": path.stem, "instruction": describe(category, top), "instruction_source": "labels", **base}
            )
    rows.sort(key=lambda r: str(r["id"]))
    return rows, skipped


def _category(program: Any, text: str) -> str:
    from proc3d.dataset.describe import category  # one reading of an extracted program's category

    return category(program, text)


def write(rows: list[dict[str, Any]], out: str) -> None:
    from proc3d.output import make_folders, write_output

    make_folders(os.path.dirname(out) or ".")
    write_output(out, "".join(json.dumps(r, ensure_ascii=False, sort_keys=True) + "\n" for r in rows))
