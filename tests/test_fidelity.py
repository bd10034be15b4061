"""The fidelity matrix (tools/fidelity.py) runs in the suite: every golden program through every
target's real tool at three settings. Any red cell fails, and so does any cell whose status
(✓ or n/a) differs from the committed docs/fidelity.md: regenerate it with
`python tools/fidelity.py --write docs/fidelity.md` and say why in the commit.
"""

from __future__ import annotations

import re
import sys

from conftest import ROOT

sys.path.insert(0, str(ROOT / "tools"))
import fidelity


def committed_statuses() -> dict[tuple[str, str], str]:
    text = (ROOT / "docs" / "fidelity.md").read_text(encoding="utf-8")
    rows = [line.strip("|").split("|") for line in text.splitlines() if line.startswith("| ")]
    header = [c.strip() for c in rows[0]]
    out = {}
    for row in rows[1:]:
        cells = [c.strip() for c in row]
        if cells[0].startswith("**") or cells[0] == "seconds":
            continue
        for target, cell in zip(header[1:], cells[1:], strict=True):
            out[(cells[0], target)] = "n/a" if cell == "n/a" else ("pass" if cell.startswith("✓") else "fail")
    return out


def test_the_matrix_is_green_and_matches_docs():
    cases, matrix, _ = fidelity.run(log=lambda s: None)
    red = [
        (name, target, cell.note)
        for target, col in matrix.items()
        for name, cell in col.items()
        if cell.status == "fail"
    ]
    assert red == []
    now = {(name, target): cell.status for target, col in matrix.items() for name, cell in col.items()}
    assert now == committed_statuses(), "docs/fidelity.md is stale: python tools/fidelity.py --write docs/fidelity.md"
    assert {c.name for c in cases} == {p.stem for p in fidelity.corpus()}
    assert re.search(r"\| \*\*passed\*\* \|", (ROOT / "docs" / "fidelity.md").read_text())
