"""What a program is about, in words: its facts (category, parts, size, settings), the describer
that captions it without a vision model, the templates that write its three instructions without
a text model, and the prompts sent to those models when there are some.

The describer and templates are deterministic: the same program gives the same words on every
run and machine, which is what lets the local and Ray engines be compared byte for byte.
"""

from __future__ import annotations

import re
from typing import Any

from proc3d.ir.core import Program

LEVELS = ("short", "medium", "long")
# Word counts asked of a text model per level, and held by the templates.
WORDS = {"short": "at most 12 words", "medium": "20 to 40 words", "long": "50 to 100 words"}

CAPTION_PROMPT = (
    "The image shows one 3D shape from {views} directions, in a grid. It is a {category} made of {parts}. "
    "Describe the shape in two or three sentences: its parts, their proportions and how they are arranged. "
    "Do not mention the views, the colours or the background."
)
INSTRUCT_PROMPT = (
    "Here is a description of a 3D shape, a {category} made of {parts}, about {size}:\n\n{caption}\n\n"
    "Its adjustable settings: {settings}.\n\n"
    "Write the request a person would type to get this shape from a 3D modelling assistant, in {words}. "
    "{style} Answer with the request only."
)
STYLE = {
    "short": "Name the object and its most visible feature.",
    "medium": "Name the object, its main parts and its overall proportions.",
    "long": "Name the object, every part, the sizes that matter and how the parts sit together.",
}


def facts(program: Program, text: str) -> dict[str, Any]:
    """Category, part names and settings (name, label, value, group) of a checked program."""
    groups = list(dict.fromkeys(p.group for p in program.params if p.group and p.group != "shape"))
    settings = [
        {"name": p.name, "label": p.display_label, "value": _plain(p.default), "group": p.group or ""}
        for p in program.params
    ]
    return {"category": category(program, text), "parts": groups, "settings": settings}


def category(program: Program, text: str) -> str:
    # An extracted program's parts are titled by their label path: its first label is the category.
    if "extracted by pcgc extract" not in text.split("\n", 1)[0]:
        return str(program.name)
    m = re.search(r'^in \w+ = \S+ "([^"/\n]+) / ', text, re.M)
    if m:
        return m.group(1).strip()
    m = re.search(r"^# \d+ boxes in \d+ parts?, an? (\w+)", text, re.M)
    return m.group(1) if m else str(program.name)


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def words(name: str) -> str:
    return name.replace("_", " ").strip()


def listing(items: list[str]) -> str:
    items = [words(i) for i in items]
    if not items:
        return "one part"
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def article(thing: str) -> str:
    return "An" if thing[:1].lower() in "aeiou" else "A"


def metres(x: float) -> str:
    return f"{x:.2g} m" if x < 1 else f"{x:.3g} m"


def size_text(size: list[float]) -> str:
    return f"{metres(size[0])} wide, {metres(size[1])} deep and {metres(size[2])} tall"


def describe(f: dict[str, Any], size: list[float]) -> str:
    """The caption when there is no vision model: the category, its parts and its size."""
    thing = words(f["category"])
    return f"{article(thing)} {thing} made of {listing(f['parts'])}, {size_text(size)}."


def setting_text(s: dict[str, Any]) -> str:
    v = s["value"]
    label = str(s["label"]).lower()
    if isinstance(v, bool):
        return f"{label} {'on' if v else 'off'}"
    if isinstance(v, float):
        return f"{label} {v:.3g}"
    if isinstance(v, list):
        return f"{label} ({', '.join(f'{x:.3g}' if isinstance(x, float) else str(x) for x in v)})"
    return f"{label} {v}"


def template(level: str, f: dict[str, Any], size: list[float]) -> str:
    """An instruction written from the labels and settings alone (no text model)."""
    thing = words(f["category"])
    parts = f["parts"]
    if level == "short":
        return f"{article(thing)} {thing} with {listing(parts[:2])}." if parts else f"{article(thing)} {thing}."
    medium = f"{article(thing)} {thing} with {listing(parts)}, about {size_text(size)}."
    if level == "medium":
        return medium
    settings = [setting_text(s) for s in f["settings"]]
    off = [words(s["group"]) for s in f["settings"] if s["value"] is False and s["group"]]
    tail = f" Leave out the {listing(off)}." if off else ""
    return f"Make {thing_phrase(thing)} with {listing(parts)}, about {size_text(size)}. Set {listing(settings)}.{tail}"


def thing_phrase(thing: str) -> str:
    return f"{article(thing).lower()} {thing}"


def caption_prompt(f: dict[str, Any], views: int) -> str:
    return CAPTION_PROMPT.format(views=views, category=words(f["category"]), parts=listing(f["parts"]))


def instruct_prompt(level: str, f: dict[str, Any], size: list[float], caption: str) -> str:
    return INSTRUCT_PROMPT.format(
        category=words(f["category"]),
        parts=listing(f["parts"]),
        size=size_text(size),
        caption=caption,
        settings=listing([setting_text(s) for s in f["settings"]]) or "none",
        words=WORDS[level],
        style=STYLE[level],
    )


def clean_reply(text: str) -> str | None:
    """A model's reply as one plain text, or None when it is empty or not text at all (no letters,
    control characters, a program or markup instead of words)."""
    t = text.strip().strip('"').strip()
    t = re.sub(r"^(request|instruction|caption)\s*:\s*", "", t, flags=re.I).strip()
    t = re.sub(r"\s+", " ", t)
    if not t or sum(c.isalpha() for c in t) < max(3, len(t) // 3):
        return None
    if any(ord(c) < 32 for c in t) or "\ufffd" in t or t.startswith(("<", "{", "[", "```")):
        return None
    return t
