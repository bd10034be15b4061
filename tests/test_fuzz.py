"""Fuzzing: no input, however broken, makes the compiler raise anything but a diagnostic."""

from __future__ import annotations

from conftest import EXAMPLES
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from proc3d import PCGError
from proc3d.diagnostics import Source
from proc3d.driver import check_source, compile_program
from proc3d.geometry.evaluate import evaluate
from proc3d.ir.text import parse_program, print_program
from proc3d.lang.formatter import format_source

TOKENS = [
    "in ", "out ", "x", "y", "legs", " = ", "=", "(", ")", "[", "]", ",", "|>", "+", "-", "*", "/", "%", "**",
    "<", "==", " and ", " or ", "not ", ".x", ".w", "1", "2.5", "-3", "1e9", "true", "false", '"s"', "@g",
    "cube(", "cylinder(", "T(", "S(", "switch(", "join(", "fill", "instance(", "radius=", "fill=", "\n",
    "#c", " ", "\t", "\\\n", "$", "'", "é", "(1, 2, 3)",
]  # fmt: skip
CORPUS = [p.read_text() for p in EXAMPLES]


def _run(text: str) -> None:
    try:
        prog = check_source(Source(text, "fuzz.pcg"))
    except PCGError as err:
        assert err.diagnostics, "a PCGError always carries a diagnostic"
        assert all(d.code.startswith("PCG") for d in err.diagnostics)
        err.render()
        return
    # Whatever checks must also print, round-trip and format; baking may still refuse (PCG032 at the
    # defaults is only a warning at check time), but only with a diagnostic.
    assert print_program(parse_program(print_program(prog))) == print_program(prog)
    format_source(text)
    try:
        compile_program(Source(text, "fuzz.pcg"), "ir")
    except PCGError as err:
        assert err.codes and "PCG102" in [w.code for w in prog.warnings]
    # The evaluator takes whatever checks: a valid mesh or a diagnostic (the vertex limit), never a crash.
    try:
        mesh = evaluate(prog, vertex_limit=200_000)
    except PCGError as err:
        assert err.codes == ["PCG400"]
    else:
        assert mesh.vertices.shape[1] == 3 and int(mesh.face_sizes.sum()) == len(mesh.corners)
        assert not len(mesh.corners) or int(mesh.corners.max()) < len(mesh.vertices)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.sampled_from(TOKENS), max_size=40).map("".join))
def test_token_soup(text: str):
    _run(text)


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200))
def test_arbitrary_text(text: str):
    _run(text)


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(CORPUS or ["out cube()\n"]), st.data())
def test_mutated_examples(text: str, data: st.DataObject):
    # Delete, duplicate or replace a slice of a real program.
    i = data.draw(st.integers(0, len(text)))
    j = data.draw(st.integers(i, min(len(text), i + 30)))
    how = data.draw(st.sampled_from(["delete", "dup", "replace"]))
    if how == "delete":
        text = text[:i] + text[j:]
    elif how == "dup":
        text = text[:j] + text[i:j] + text[j:]
    else:
        text = text[:i] + data.draw(st.sampled_from(TOKENS)) + text[j:]
    _run(text)


@settings(max_examples=150, deadline=None)
@given(st.binary(max_size=300))
def test_ir_text_parser_on_garbage(blob: bytes):
    text = "pcg-ir 1\n" + blob.decode("utf-8", "replace")
    try:
        parse_program(text)
    except PCGError as err:
        assert err.codes
