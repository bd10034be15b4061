"""The training records of `pcgc finetune`: chat rows as `pcgc dataset build` exports them, checked.

A row is `{"messages": [{"role": "system", ...}, {"role": "user", ...}, {"role": "assistant", ...}]}`
(an `id` and other fields are kept out of training). The last message is the assistant's program,
and it must compile: a model is taught only programs that pcgc accepts. A line that is not such a
record is a PCG612 warning at its line, and is skipped; the summary counts it. Each kept row becomes
trl's conversational prompt-completion form, so the loss is taken on the program alone.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Any

from proc3d.diagnostics import Diagnostic, PCGError, Source, Span

ROLES = ("system", "user", "assistant")


@dataclass
class Records:
    path: str
    rows: list[dict[str, Any]] = field(default_factory=list)  # {"prompt": [...], "completion": [...]}
    skipped: list[Diagnostic] = field(default_factory=list)
    source: Source | None = None

    @property
    def digest(self) -> str:
        """A hash of what is trained on: a resumed run must see the same rows."""
        text = "".join(json.dumps(r, sort_keys=True) + "\n" for r in self.rows)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]

    def jsonl(self) -> str:
        return "".join(json.dumps(r, sort_keys=True, ensure_ascii=False) + "\n" for r in self.rows)


def read(path: str) -> Records:
    """The records of a JSONL file; OSError or UnicodeDecodeError if it cannot be read at all."""
    with open(path, encoding="utf-8") as f:
        text = f.read()
    out = Records(path, source=Source(text, path))
    for number, line in enumerate(text.split("\n"), 1):
        if not line.strip():
            continue
        row, why = record(line)
        if row is None:
            span = Span(number, 1, number, max(2, len(line) + 1))
            hint = (
                "each line is one JSON object with `messages`: the user's instruction, then the assistant's "
                "program, as `pcgc dataset build` writes train.jsonl"
            )
            out.skipped.append(Diagnostic("PCG612", f"line {number} is skipped: {why}", span, hint, "warning"))
        else:
            out.rows.append(row)
    return out


def record(line: str) -> tuple[dict[str, Any] | None, str]:
    """(prompt-completion row, "") for a good line, else (None, why)."""
    try:
        value = json.loads(line)
    except json.JSONDecodeError as err:
        return None, f"not JSON ({err.msg} at column {err.colno})"
    messages = value.get("messages") if isinstance(value, dict) else None
    if not isinstance(messages, list) or not messages:
        return None, "not a chat record (no `messages` list)"
    for m in messages:
        if not isinstance(m, dict) or m.get("role") not in ROLES or not isinstance(m.get("content"), str):
            return None, "a message is not {role: system|user|assistant, content: text}"
    roles = [m["role"] for m in messages]
    if roles[-1] != "assistant" or "user" not in roles or roles.count("system") > (roles[0] == "system"):
        return None, "the messages do not end with the assistant's program after a user's instruction"
    program = messages[-1]["content"]
    try:
        from proc3d.driver import check_source

        check_source(Source(program, "program.pcg"))
    except PCGError as err:
        first = err.diagnostics[0]
        where = f" (line {first.span.line})" if first.span is not None else ""
        return None, f"its program does not compile: {first.code} {first.message}{where}"
    prompt = [{"role": m["role"], "content": m["content"]} for m in messages[:-1]]
    return {"prompt": prompt, "completion": [{"role": "assistant", "content": program}]}, ""
