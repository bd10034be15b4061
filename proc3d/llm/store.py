"""The example store that generation retrieves from: the golden corpus plus `pcgc dataset` JSONL.

Retrieval is BM25 (bm25s) over each example's instruction and part names, as in the Proc3D paper
(GPT-4o with 20 BM25-retrieved examples). Ties keep the store's order, which is sorted, so the same
prompt always gets the same examples.
"""

from __future__ import annotations

import json
import pathlib
import re
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

_ROOT = pathlib.Path(__file__).resolve().parent.parent.parent
GOLDEN_DIRS = (_ROOT / "examples", _ROOT / "tests" / "golden")
# Programs in the corpus that exist to test the compiler, not to show how to model a shape.
NOT_EXAMPLES = frozenset({"empty_switch", "zero_size", "deep_joins", "many_parts", "every_node"})


@dataclass(frozen=True)
class Example:
    id: str
    instruction: str
    program: str
    source: str

    @property
    def document(self) -> str:
        # What BM25 sees: the instruction and the names in the program (legs, seat, drawer_count).
        names = " ".join(re.findall(r"^\s*(?:in\s+)?([A-Za-z_]\w*)\s*=", self.program, re.M))
        return f"{self.instruction} {names.replace('_', ' ')}"


def instruction_of(program: str, fallback: str) -> str:
    """A hand-written program's first comment says what it is: `# table.pcg — a filleted top …`."""
    for line in program.splitlines():
        if line.startswith("#"):
            text = line.lstrip("# ").strip()
            return text.split(" — ", 1)[-1] if " — " in text else text
        if line.strip():
            break
    return fallback.replace("_", " ")


def golden_examples() -> list[Example]:
    out = []
    for folder in GOLDEN_DIRS:
        for path in sorted(folder.glob("*.pcg")):
            if path.stem in NOT_EXAMPLES or path.stem.startswith("node_"):  # a new node's own golden
                continue
            text = path.read_text(encoding="utf-8")
            out.append(Example(path.stem, instruction_of(text, path.stem), text, str(path)))
    return out


def jsonl_examples(path: str) -> list[Example]:
    out = []
    for n, line in enumerate(pathlib.Path(path).read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        row: dict[str, Any] = json.loads(line)
        out.append(Example(str(row.get("id", f"{path}:{n}")), str(row["instruction"]), str(row["program"]), path))
    return out


class Store:
    def __init__(self, examples: list[Example]) -> None:
        self.examples = examples

    @staticmethod
    def default(extra: Sequence[str] = ()) -> Store:
        examples = golden_examples()
        for path in extra:
            examples.extend(jsonl_examples(path))
        return Store(examples)

    @cached_property
    def _index(self) -> Any:
        from proc3d.optional import require

        bm25s = require("bm25s", "example retrieval (BM25)")  # lazily: scipy comes with it
        index = bm25s.BM25()
        index.index(bm25s.tokenize([e.document for e in self.examples], show_progress=False), show_progress=False)
        return index

    def retrieve(self, query: str, k: int, exclude: str | None = None) -> list[Example]:
        """The k best examples for the query (`exclude`: an id left out, for leave-one-out tests)."""
        if k <= 0 or not self.examples:
            return []
        from proc3d.optional import require

        bm25s = require("bm25s", "example retrieval (BM25)")
        pool = len(self.examples)
        docs, scores = self._index.retrieve(bm25s.tokenize([query], show_progress=False), k=pool, show_progress=False)
        ranked = sorted(zip(docs[0].tolist(), scores[0].tolist(), strict=True), key=lambda p: (-p[1], p[0]))
        picked = [self.examples[i] for i, _ in ranked if self.examples[i].id != exclude]
        return picked[:k]
