"""The generated docs match the node table and the error catalogue (regenerate: make docs)."""

from __future__ import annotations

import sys

from conftest import ROOT

from proc3d.docgen import errors_md, nodes_md

sys.path.insert(0, str(ROOT / "tools"))
from error_examples import render_example

from proc3d.ir.table import ALL


def test_nodes_md_is_current():
    assert (ROOT / "docs" / "nodes.md").read_text() == nodes_md(), "run `make docs`"


def test_errors_md_is_current():
    assert (ROOT / "docs" / "errors.md").read_text() == errors_md(render_example), "run `make docs`"


def test_every_node_is_documented():
    text = nodes_md()
    for n in ALL:
        documented = (f"— IR `{n.name}`", f"### `{n.name}`", f"- **`{n.name}`** ({n.result})")
        assert any(d in text for d in documented), n.name


def test_language_spec_exists_and_covers_the_basics():
    text = (ROOT / "docs" / "language.md").read_text()
    for topic in ("|>", "degrees", "Z-up", "int", "vector", "out", "@", "#"):
        assert topic in text, topic


def test_language_examples_still_hold():
    # Every ```pcg block in the spec compiles cleanly, unless the block after it shows its errors.
    import re

    import proc3d

    text = (ROOT / "docs" / "language.md").read_text()
    blocks = re.findall(r"```(\w+)\n(.*?)```", text, re.S)
    checked = 0
    for i, (lang, body) in enumerate(blocks):
        if lang != "pcg":
            continue
        shown = blocks[i + 1][1] if i + 1 < len(blocks) and blocks[i + 1][0] == "text" else ""
        if "error[" in shown:
            try:
                proc3d.check(body, filename="doc.pcg")
            except proc3d.PCGError as err:
                for code in re.findall(r"error\[(PCG\d+)\]", shown):
                    assert code in err.codes, (code, body)
            else:
                raise AssertionError(f"expected errors from:\n{body}")
        else:
            prog = proc3d.check(body, filename="doc.pcg")
            assert prog.warnings == (), (body, [w.message for w in prog.warnings])
        checked += 1
    assert checked >= 8
