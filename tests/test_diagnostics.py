"""Every diagnostic code fires on its catalogue example; its rendered message is pinned by a snapshot."""

from __future__ import annotations

import re
import sys

import pytest
from conftest import ROOT

from proc3d import PCGError
from proc3d.diagnostics import Diagnostic, Source, Span
from proc3d.errors import CATALOGUE, CODES, Entry

sys.path.insert(0, str(ROOT / "tools"))
from error_examples import render_example, trigger


@pytest.mark.parametrize("entry", CATALOGUE, ids=[e.code for e in CATALOGUE])
def test_code_fires_and_renders(entry: Entry, snapshot):
    diags, _ = trigger(entry)
    assert entry.code in [d.code for d in diags if isinstance(d, Diagnostic)]
    text = render_example(entry)
    assert text.startswith(("error[", "warning["))
    assert re.search(r"^\s*--> ", text, re.M)
    assert text == snapshot


def test_catalogue_is_complete_and_ordered():
    codes = [e.code for e in CATALOGUE]
    assert codes == sorted(codes) and len(set(codes)) == len(codes)
    # Every code the compiler can emit is in the catalogue (so documented and tested).
    import pathlib

    src = pathlib.Path(__file__).resolve().parent.parent / "proc3d"
    used = set()
    for path in src.rglob("*.py"):
        used |= set(re.findall(r'"(PCG\d{3})"', path.read_text()))
    assert used <= set(CODES), sorted(used - set(CODES))


def test_rendering_has_rustc_shape():
    src = Source("in h = 1.0\nlegs = cylnder(radius=h)\nout legs\n", "chair.pcg")
    d = Diagnostic("PCG012", "unknown node 'cylnder'", Span(2, 8, 2, 15), "did you mean 'cylinder'?")
    assert d.render(src) == (
        "error[PCG012]: unknown node 'cylnder'\n"
        " --> chair.pcg:2:8\n"
        "  |\n"
        "2 | legs = cylnder(radius=h)\n"
        "  |        ^^^^^^^\n"
        "  = help: did you mean 'cylinder'?"
    )


def test_errors_carry_structured_data():
    import proc3d

    with pytest.raises(PCGError) as err:
        proc3d.check("a = cube(raduis=1)\nout a\n", filename="x.pcg")
    (d,) = err.value.to_dicts()
    assert d == {
        "code": "PCG013",
        "severity": "error",
        "message": "cube has no argument 'raduis'",
        "file": "x.pcg",
        "line": 1,
        "col": 10,
        "end_line": 1,
        "end_col": 18,
        "help": "cube(size=(1.0, 1.0, 1.0), vertices_x=2, vertices_y=2, vertices_z=2)",
    }


def test_did_you_mean_for_keywords_names_and_nodes():
    import proc3d

    with pytest.raises(PCGError) as err:
        proc3d.check("in seat_width = 1.0\na = cylinder(raduis=seat_widht)\nb = cub()\nout join(a, b)\n")
    helps = [d.help for d in err.value.diagnostics]
    assert "did you mean 'radius'?" in helps
    assert "did you mean 'seat_width'?" in helps
    assert "did you mean 'cube'?" in helps


def test_a_signature_hint_shows_an_implicit_input_as_the_field_it_reads():
    import proc3d

    # random_value's ID has no default: left out, it is each element's index (found by the fuzzer).
    with pytest.raises(PCGError) as err:
        proc3d.check("out realize(random_value(grid(), cube(), scale=(1, 1, 2)))\n")
    [d] = err.value.diagnostics
    assert d.code == "PCG013" and d.help is not None and d.help.endswith(", seed=0, id=index)")


def test_caret_width_and_tabs():
    src = Source("x =\tcube(size=zz)\nout x\n", "t.pcg")
    d = Diagnostic("PCG010", "unknown name 'zz'", Span(1, 15, 1, 17), None)
    lines = d.render(src).splitlines()
    assert lines[3] == "1 | x = cube(size=zz)"
    assert lines[4] == "  |               ^^"
