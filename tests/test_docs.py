"""The generated docs match the node table and the error catalogue (regenerate: make docs)."""

from __future__ import annotations

from conftest import ROOT

from proc3d.docgen import errors_md, nodes_md
from proc3d.ir.table import ALL


def test_nodes_md_is_current():
    assert (ROOT / "docs" / "nodes.md").read_text() == nodes_md(), "run `make docs`"


def test_errors_md_is_current():
    assert (ROOT / "docs" / "errors.md").read_text() == errors_md(), "run `make docs`"


def test_every_node_is_documented():
    text = nodes_md()
    for n in ALL:
        assert f"— IR `{n.name}`" in text or f"### `{n.name}`" in text, n.name


def test_language_spec_exists_and_covers_the_basics():
    text = (ROOT / "docs" / "language.md").read_text()
    for topic in ("|>", "degrees", "Z-up", "int", "vector", "out", "@", "#"):
        assert topic in text, topic
