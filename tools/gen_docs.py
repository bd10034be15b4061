"""Regenerate docs/nodes.md and docs/errors.md from the node table and the error catalogue."""

from __future__ import annotations

import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tools")]

from error_examples import render_example  # noqa: E402

from proc3d.docgen import errors_md, nodes_md  # noqa: E402


def main() -> None:
    for name, text in (("nodes.md", nodes_md()), ("errors.md", errors_md(render_example))):
        path = ROOT / "docs" / name
        path.write_text(text, encoding="utf-8")
        print(f"wrote {path.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
