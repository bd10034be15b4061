"""The IR text format prints and parses back to the very same ops, after every pass."""

from __future__ import annotations

import pytest
from conftest import EXAMPLES, lower

from proc3d import PCGError
from proc3d.ir.passes import PASS_NAMES, PipelineOptions, run_pipeline
from proc3d.ir.text import parse_program, print_program


def roundtrip(text: str) -> None:
    prog = lower(text)
    for after in PASS_NAMES:
        p = run_pipeline(prog, PipelineOptions(after=after))
        printed = print_program(p)
        back = parse_program(printed)
        assert print_program(back) == printed, after
        assert back.output is p.output, after  # hash-consing: parsing rebuilds the same objects
        assert [q.to_dict() for q in back.params] == [q.to_dict() for q in p.params]


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_examples_roundtrip_after_every_pass(path):
    roundtrip(path.read_text())


def test_hostile_labels_and_names_roundtrip():
    src = (
        'in evil = 1.0 [0, 2] "\\"); import os; os.system(\\"rm -rf /\\")" "line\\nbreak \\\\ } {" @__import__\n'
        "__class__ = cube(size=evil)\nout __class__\n"
    )
    roundtrip(src)
    printed = print_program(run_pipeline(lower(src)))
    assert 'label="\\"); import os; os.system(\\"rm -rf /\\")"' in printed
    assert 'description="line\\nbreak \\\\ } {"' in printed


def test_all_value_kinds_roundtrip():
    roundtrip(
        "in n = 3 [1, 9]\nin on = false\nin v = (1.5, -2, 3e-3)\nin f = 0.1\n"
        "x = cube(size=v * f + (n, n, 1)) |> R(0, 0, f * 90)\n"
        'y = switch(on and n > 2 or not on, x, cylinder(vertices=n + 3, fill="none"))\n'
        'out join(y, torus() |> mirror(axis="y"), array(uv_sphere(), n, v))\n'
    )


@pytest.mark.parametrize(
    "text",
    [
        "pcg-ir 2\nout %0\n",
        "pcg-ir 1\n%0 = cube((1.0, 1.0, 1.0), 2, 2, 2) : meshy\nout %0\n",
        "pcg-ir 1\n%0 = cube(%9, 2, 2, 2) : mesh\nout %0\n",
        "pcg-ir 1\n%0 = cube(@nope, 2, 2, 2) : mesh\nout %0\n",
        "pcg-ir 1\n%0 = cube((1.0, 1.0, 1.0), 2, 2, 2) : mesh\n",
        "pcg-ir 1\nparam @x : mesh = 1\nout %0\n",
        "pcg-ir 1\nthis is not ir\n",
    ],
)
def test_bad_ir_text_is_a_diagnostic(text: str):
    with pytest.raises(PCGError) as err:
        parse_program(text)
    assert err.value.codes == ["PCG060"]
