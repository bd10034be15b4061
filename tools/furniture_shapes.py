"""Write PartNet-style part hierarchies (StructureNet JSON) of the five furniture categories, for
`pcgc dataset build` to extract: the "extracted PartNet-style shapes" of the fine-tuning data.

    python tools/furniture_shapes.py N OUT_DIR

The shapes come from proc3d/extract/furniture.py (seeded: the same N files on every machine).
"""

from __future__ import annotations

import json
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))


def main(argv: list[str]) -> int:
    from proc3d.extract.furniture import CATEGORIES, generate

    if len(argv) != 2 or not argv[0].isdigit():
        print(__doc__, file=sys.stderr)
        return 2
    count, out = int(argv[0]), pathlib.Path(argv[1])
    out.mkdir(parents=True, exist_ok=True)
    for n in range(count):
        category = CATEGORIES[n % len(CATEGORIES)]
        shape = generate(category, n // len(CATEGORIES))
        (out / f"{category.lower()}_{n:03d}.json").write_text(json.dumps(shape, sort_keys=True) + "\n")
    print(f"wrote {count} shapes to {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
