"""Names and text from labels: identifiers for parts and parameters, and the text a label may
put in a PCG comment or string. A label is data: it never becomes code."""

from __future__ import annotations

import re

RESERVED = frozenset({"in", "out", "and", "or", "not", "true", "false", "rotation", "T", "R", "S"})


def identifier(label: str) -> str:
    name = re.sub(r"[^a-z0-9_]+", "_", label.strip().lower()).strip("_") or "part"
    if name[0].isdigit():
        name = "part_" + name
    return name + "_part" if name in RESERVED else name


def string(text: str) -> str:
    """Text for inside a PCG string literal: its quotes, backslashes and line breaks escaped."""
    flat = comment(text)
    return flat.replace("\\", "\\\\").replace('"', '\\"')


def comment(text: str) -> str:
    return "".join(" " if ord(c) < 32 or c in "\x7f\x85\u2028\u2029" else c for c in text)
