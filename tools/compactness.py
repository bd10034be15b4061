"""Token compactness: each example as PCG, as Infinigen code and as Blender Python.

    TIKTOKEN_CACHE_DIR=../shared/data/tiktoken-cache python tools/compactness.py [--markdown]

Counts o200k_base (GPT-4o) tokens with tiktoken, offline when TIKTOKEN_CACHE_DIR holds the BPE
file (../shared/data/tiktoken-cache does). The generated files carry fixed helpers (the Infinigen
module's two small functions, the Blender script's copy of blender_support.py); the "graph"
columns count only the part that changes with the program (`geometry_nodes` / `build`), which is
what the paper compares. Ratios are generated tokens / PCG tokens.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from proc3d.diagnostics import Source  # noqa: E402
from proc3d.driver import compile_program  # noqa: E402


def _function(code: str, name: str) -> str:
    """The text of a top-level function in generated code."""
    match = re.search(rf"^def {name}\(.*?(?=^def |^if __name__|\Z)", code, re.S | re.M)
    assert match is not None, name
    return match.group(0)


def rows() -> list[tuple[str, int, int, int, int, int]]:
    import tiktoken

    os.environ.setdefault("TIKTOKEN_CACHE_DIR", str(ROOT.parent / "shared" / "data" / "tiktoken-cache"))
    enc = tiktoken.get_encoding("o200k_base")
    out = []
    for path in sorted((ROOT / "examples").glob("*.pcg")):
        text = path.read_text()
        source = Source(text, str(path))
        infinigen = str(compile_program(source, "infinigen")[1])
        blender = str(compile_program(source, "blender")[1])
        out.append(
            (
                path.stem,
                len(enc.encode(text)),
                len(enc.encode(_function(infinigen, "geometry_nodes"))),
                len(enc.encode(infinigen)),
                len(enc.encode(_function(blender, "build"))),
                len(enc.encode(blender)),
            )
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args()
    data = rows()
    head = ("example", "PCG", "Infinigen graph", "×", "Infinigen file", "Blender graph", "×", "Blender file")
    lines: list[tuple[object, ...]] = []
    for name, pcg, ig, inf, bg, bl in data:
        lines.append((name, pcg, ig, f"{ig / pcg:.1f}", inf, bg, f"{bg / pcg:.1f}", bl))
    total = [sum(int(r[i]) for r in data) for i in range(1, 6)]
    lines.append(
        (
            "total",
            total[0],
            total[1],
            f"{total[1] / total[0]:.1f}",
            total[2],
            total[3],
            f"{total[3] / total[0]:.1f}",
            total[4],
        )
    )
    if args.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for row in lines:
            print("| " + " | ".join(str(c) for c in row) + " |")
    else:
        print(f"{head[0]:15}" + "".join(f"{h:>16}" for h in head[1:]))
        for row in lines:
            print(f"{row[0]:15}" + "".join(f"{c!s:>16}" for c in row[1:]))


if __name__ == "__main__":
    main()
