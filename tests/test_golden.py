"""The golden corpus (examples/ and tests/golden/): what it must hold, a snapshot of every
target's output for every program, and byte-for-byte determinism across processes.

A snapshot change is a reviewed diff: run `pytest tests/test_golden.py --snapshot-update`, read
the diff, and say in the commit why the output changed.
"""

from __future__ import annotations

import filecmp
import os
import re
import subprocess
import sys
from collections import Counter

import pytest
from conftest import ROOT
from golden_outputs import TARGETS, corpus, output
from syrupy.extensions.single_file import SingleFileSnapshotExtension, WriteMode

from proc3d.diagnostics import Source
from proc3d.driver import lower_source
from proc3d.ir.passes import legalize
from proc3d.ir.table import FIELD_INPUTS, NODES

PROGRAMS = corpus()
GOLDEN = ROOT / "tests" / "golden"


def test_the_corpus_holds_what_it_must():
    names = {p.stem for p in PROGRAMS}
    assert len(PROGRAMS) >= 30
    categories = {
        "chairs": {"office_chair", "bar_stool", "rocking_chair", "dining_chair", "armchair"},
        "tables": {"table", "round_pedestal_table", "coffee_table"},
        "beds": {"bed", "bunk_bed"},
        "storage": {"cabinet", "wardrobe", "bookshelf", "nightstand"},
        "trash cans": {"trash_can", "pedal_bin", "recycling_bin"},
        "other shapes": {"olympic_rings", "lamp", "airplane", "dog", "staircase", "gear", "vase", "planter"},
        "edge cases": {"empty_switch", "zero_size", "deep_joins", "many_parts", "every_node"},
    }
    for group, members in categories.items():
        assert members <= names, (group, members - names)
    many = lower_source(Source((GOLDEN / "many_parts.pcg").read_text(), "many_parts.pcg"))
    assert len([n for n in many.names.values() if n.startswith("part")]) == 500
    deep = (GOLDEN / "deep_joins.pcg").read_text()
    assert deep.count("join(") >= 40


def test_every_node_is_used_at_least_twice():
    # every_node.pcg is pinned: a node added later is used twice in its own golden, node_NAME.pcg
    # (docs/contributing.md), so adding a node changes no other program's snapshots.
    every = lower_source(Source((GOLDEN / "every_node.pcg").read_text(), "every_node.pcg"))
    used = Counter(op.name for op in every.body)
    for own in GOLDEN.glob("node_*.pcg"):
        name = own.stem.removeprefix("node_")
        assert name in NODES, f"{own.name} names no node"
        own_program = lower_source(Source(own.read_text(), own.name))
        used[name] += Counter(op.name for op in own_program.body)[name]
        # A core node only a lowering makes (align_rotation's rotation.align_euler) counts in the
        # golden of the node it lowers.
        for core, n in Counter(op.name for op in legalize.run(own_program, frozenset()).body).items():
            if "." in core and core not in (o.name for o in own_program.body):
                used[core] += n
        if name in FIELD_INPUTS:  # one op however often it is named: count the uses in the code
            code = "\n".join(line.split("#")[0] for line in own.read_text().splitlines())
            used[name] += len(re.findall(rf"\b{name}\b", code)) - 1
    assert sorted(n for n in NODES if used[n] < 2) == []


class Text(SingleFileSnapshotExtension):
    _write_mode = WriteMode.TEXT


def _extension(ext: str) -> type[Text]:
    return type(f"Text_{ext}", (Text,), {"file_extension": ext})


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("path", PROGRAMS, ids=[p.stem for p in PROGRAMS])
def test_snapshot(path, target, snapshot):
    ext, text = output(path, target)
    assert text == snapshot(extension_class=_extension(ext))


def test_output_is_byte_identical_across_processes(tmp_path):
    """Two separate processes (different hash seeds) emit every program to every target."""
    runs = []
    for seed in ("1", "12345"):
        out = tmp_path / f"run{seed}"
        env = {**os.environ, "PYTHONHASHSEED": seed}
        subprocess.run(
            [sys.executable, str(ROOT / "tests" / "golden_outputs.py"), str(out)], check=True, env=env, timeout=1200
        )
        runs.append(out)
    files = sorted(p.name for p in runs[0].iterdir())
    assert len(files) == len(PROGRAMS) * len(TARGETS)
    _, mismatch, errors = filecmp.cmpfiles(runs[0], runs[1], files, shallow=False)
    assert mismatch == [] and errors == []
