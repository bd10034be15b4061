"""The distribution of parameters and tokens of extracted programs over assembled furniture, for
docs/extract.md: per category, N generated shapes (proc3d/extract/furniture.py, default noise),
extracted in both styles.

    python tools/extract_report.py [N]

For each category and style: parameters and o200k tokens (mean, min-max), and for compact style
also the worst corner's distance from its input box (in % of the shape's diagonal), the boxes
written as copies by symmetry, and the shapes where a contact broke when one float parameter was
set to either end of its range (proc3d/extract/check.py). The real StructureNet chair comes first.
"""

from __future__ import annotations

import json
import pathlib
import sys
import tempfile
from collections.abc import Sequence

ROOT = pathlib.Path(__file__).resolve().parent.parent


def _stats(xs: Sequence[float], fmt: str = "{:.0f}") -> str:
    return f"{fmt.format(sum(xs) / len(xs))} ({fmt.format(min(xs))}-{fmt.format(max(xs))})"


def main(argv: list[str]) -> int:
    import numpy as np

    from proc3d.diagnostics import Source
    from proc3d.driver import check_source
    from proc3d.extract import build, load
    from proc3d.extract.check import attachment_failures, built_boxes, deviation
    from proc3d.extract.dataset import token_counter
    from proc3d.extract.furniture import CATEGORIES, generate

    n = int(argv[0]) if argv else 50
    count = token_counter()
    if count is None:
        print("tiktoken's o200k file is not on disk (see ../shared/data/README.md)", file=sys.stderr)
        return 1
    real = ROOT / "tests" / "data" / "structurenet" / "example_boxshape.json"
    print("| shapes | style | parameters | o200k tokens | worst corner (% of diagonal) | copies | contacts broken |")
    print("|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = pathlib.Path(tmp_name)
        sets: list[tuple[str, list[pathlib.Path]]] = [("real StructureNet chair", [real])]
        for category in CATEGORIES:
            paths = []
            for seed in range(n):
                path = tmp / f"{category}{seed}.json"
                path.write_text(json.dumps(generate(category, seed)))
                paths.append(path)
            sets.append((f"{n} {category}", paths))
        for name, paths in sets:
            for style in ("exact", "compact"):
                params, tokens, worst, copies, broken = [], [], [], [], 0
                for path in paths:
                    h = load(path)
                    e = build(h, "shape", style=style)
                    params.append(e.params)
                    tokens.append(count(e.text))
                    copies.append(e.compacted)
                    if style == "compact":
                        program = check_source(Source(e.text, "shape.pcg"))
                        expected = [leaf.box.corners() for leaf in h.root.leaves() if leaf.box is not None]
                        pts = np.concatenate(expected)
                        diagonal = float(np.linalg.norm(pts.max(0) - pts.min(0)))
                        worst.append(100 * deviation(expected, built_boxes(program)) / diagonal)
                        broken += bool(attachment_failures(program))
                corner = _stats(worst, "{:.1f}") if worst else "< 1e-5 (exact)"
                cells = [name, style, _stats(params), _stats(tokens), corner, _stats(copies, "{:.1f}")]
                cells.append(f"{broken} of {len(paths)}" if style == "compact" else "-")
                print("| " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main(sys.argv[1:]))
