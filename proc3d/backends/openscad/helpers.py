"""The helper library (`templates/openscad/helpers.scad`): Blender's node semantics as OpenSCAD
functions and modules, of which a model carries only those it uses."""

from __future__ import annotations

from collections.abc import Iterable

from proc3d.backends.templating import TEMPLATES


def _helper_blocks() -> dict[str, tuple[tuple[str, ...], str]]:
    """name -> (dependencies, text), from the `//@ name: deps` markers in helpers.scad."""
    text = (TEMPLATES / "openscad" / "helpers.scad").read_text(encoding="utf-8")
    blocks: dict[str, tuple[tuple[str, ...], str]] = {}
    for chunk in text.split("\n//@ ")[1:]:
        head, _, body = chunk.partition("\n")
        name, _, deps = head.partition(":")
        blocks[name.strip()] = (tuple(deps.split()), body.strip())
    return blocks


HELPERS = _helper_blocks()


def helper_text(names: Iterable[str]) -> str:
    wanted: list[str] = []
    stack = sorted(set(names), reverse=True)
    while stack:
        n = stack.pop()
        if n in wanted:
            continue
        wanted.append(n)
        stack += HELPERS[n][0]
    return "\n\n".join(HELPERS[n][1] for n in sorted(wanted))
