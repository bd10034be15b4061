"""proc3d.literals: each syntax's literals, on one float formatting (the shortest exact text)."""

from __future__ import annotations

import math

from proc3d import literals


def test_every_syntax_writes_a_float_as_its_shortest_exact_text():
    v = 0.1 + 0.2
    assert literals.shortest(v) == "0.30000000000000004"
    for write in (literals.pcg, literals.openscad, literals.usd, literals.python):
        assert write(v) == "0.30000000000000004"
    assert literals.message(v) == "0.3"  # a message rounds, to what float32 holds


def test_the_syntaxes_differ_in_booleans_integers_and_vectors():
    assert [literals.pcg(x) for x in (True, 3, 2.0, (1.0, 2.0, 3.5))] == ["true", "3", "2.0", "(1.0, 2.0, 3.5)"]
    assert [literals.openscad(x) for x in (False, 3, 2.0, -0.0, (1.0, 2.0, 3.5))] == [
        "false",
        "3",
        "2",
        "0",
        "[1, 2, 3.5]",
    ]
    assert literals.openscad(1e15) == "1000000000000000.0"  # beyond exact integers: as a float
    assert [literals.usd(x) for x in (True, 3, 2.0, (1, 2.0, 3.5))] == ["true", "3", "2.0", "(1.0, 2.0, 3.5)"]
    assert [literals.python(x) for x in (None, True, math.inf, "a'b", [1], (1,))] == [
        "None",
        "True",
        "float('inf')",
        '"a\'b"',
        "[1]",
        "(1,)",
    ]
    assert literals.message((0.1, 2, 1e-7)) == "(0.1, 2, 1e-07)"
