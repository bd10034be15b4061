"""The examples: clean, formatted, and together they use every node."""

from __future__ import annotations

from conftest import EXAMPLES, check, lower

from proc3d.diagnostics import Diagnostics
from proc3d.ir.passes import PipelineOptions, legalize, run_pipeline, specialize
from proc3d.ir.table import NODES

REQUIRED = {
    "table",
    "office_chair",
    "dining_chair",
    "bed",
    "cabinet",
    "trash_can",
    "bookshelf",
    "olympic_rings",
}


def test_required_examples_exist():
    assert {p.stem for p in EXAMPLES} >= REQUIRED
    assert len(EXAMPLES) >= 8


def test_examples_have_no_warnings(example):
    prog = check(example.read_text())
    assert prog.warnings == (), [w.message for w in prog.warnings]
    assert prog.params, "an example exposes parameters"


def test_every_geometry_and_value_node_is_used():
    used: set[str] = set()
    for path in EXAMPLES:
        prog = lower(path.read_text())
        used |= {op.name for op in prog.body}
        used |= {op.name for op in legalize.run(prog, frozenset()).body}  # core nodes only lowerings make
    must = {n for n in NODES if not n.startswith(("math.", "vector."))}
    assert must - used == set(), sorted(must - used)
    for common in ("math.add", "math.subtract", "math.multiply", "math.divide", "math.min", "math.max"):
        assert common in used


def test_every_example_bakes_at_other_settings(example):
    # Flip every bool and move every number to the top of its range: still a valid constant program.
    prog = lower(example.read_text())
    values: dict[str, object] = {}
    for p in prog.params:
        if p.type.name == "bool":
            values[p.name] = not p.default
        elif p.max is not None:
            values[p.name] = p.max
    checked = specialize.check_values(prog, values, d := Diagnostics())
    assert not d.items
    baked = run_pipeline(prog, PipelineOptions(native=frozenset(), values=checked))
    assert baked.params == () and all(op.name != "param" for op in baked.body)
