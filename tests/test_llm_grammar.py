"""The grammars for constrained decoding.

The exported plain grammar must accept every golden program and reject what pcgc's parser rejects;
both dialects are run by the real engines (lark, and llama.cpp's own grammar sampler through
tools/gbnf_accepts.py). The scoped per-line grammars must only admit lines that type-check, never
an undefined name, and in strict mode lines that pass every check."""

from __future__ import annotations

import json
import pathlib
import random
import subprocess

import pytest
from conftest import ROOT
from hypothesis import Phase, given, settings
from hypothesis import strategies as st
from lark import Lark
from lark.exceptions import LarkError

from proc3d.diagnostics import PCGError, Source
from proc3d.driver import check_source, lower_source
from proc3d.ir.types import BOOL, CURVE, FLOAT, INT, MESH, VECTOR, GeometryType
from proc3d.lang.parser import parse_source
from proc3d.llm.cfg import Grammar, sample
from proc3d.llm.scoped import RESERVED, Scope, line_grammar
from proc3d.llm.syntax import export

GOLDEN = sorted((ROOT / "examples").glob("*.pcg")) + sorted((ROOT / "tests" / "golden").glob("*.pcg"))
ERRORS = sorted((ROOT / "tests" / "golden" / "errors").glob("*.pcg"))


def _parser_rejects(path: pathlib.Path) -> bool:
    try:
        parse_source(Source(path.read_text(encoding="utf-8"), path.name))
    except PCGError:
        return True
    return False


SYNTAX_ERRORS = [p for p in ERRORS if _parser_rejects(p)]
# Beyond the parser, the exported grammar also refuses a program without exactly one final `out`
# and a default that is not a literal: the language a decoder should produce.
STRUCTURE_ERRORS = [p for p in ERRORS if p.stem in ("no_output", "two_outputs", "default_not_literal", "empty_program")]


def test_the_corpora_are_what_the_tests_say():
    # 19 examples, 50 golden programs: mug and node_arc came with arc; with fields (issue 16) the
    # examples fence, ottoman and chain (curve_to_points), 5 acceptance programs and 18 node_*.pcg;
    # with the mesh nodes side_table, lantern and 5 node_*.pcg; with the curves star_tray and 5 more.
    assert len(GOLDEN) == 69
    assert {p.stem for p in SYNTAX_ERRORS} >= {
        "missing_paren",
        "semicolon",
        "unterminated_label",
        "bad_escape",
        "keyword_as_name",
    }


@pytest.fixture(scope="module")
def lark_parser() -> Lark:
    return Lark(export("lark"), parser="earley", lexer="dynamic")


def _lark_accepts(parser: Lark, text: str) -> bool:
    try:
        parser.parse(text)
    except LarkError:
        return False
    return True


@pytest.mark.parametrize("path", GOLDEN, ids=[p.stem for p in GOLDEN])
def test_lark_grammar_accepts_golden(lark_parser, path):
    assert _lark_accepts(lark_parser, path.read_text(encoding="utf-8"))


@pytest.mark.parametrize(
    "path", SYNTAX_ERRORS + STRUCTURE_ERRORS, ids=[p.stem for p in SYNTAX_ERRORS + STRUCTURE_ERRORS]
)
def test_lark_grammar_rejects_syntax_errors(lark_parser, path):
    assert not _lark_accepts(lark_parser, path.read_text(encoding="utf-8"))


def gbnf_verdicts(llama_python: str, grammar: str, texts: list[str], tmp: pathlib.Path) -> list[bool]:
    from proc3d.llm.local import gguf_path

    (tmp / "g.gbnf").write_text(grammar, encoding="utf-8")
    (tmp / "t.json").write_text(json.dumps(texts), encoding="utf-8")
    run = subprocess.run(
        [
            llama_python,
            str(ROOT / "tools" / "gbnf_accepts.py"),
            str(tmp / "g.gbnf"),
            str(tmp / "t.json"),
            gguf_path(llama_python),
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert run.returncode == 0, run.stdout + run.stderr[-2000:]
    return [v["ok"] for v in json.loads(run.stdout)]


def test_gbnf_grammar_in_llama_cpp(llama_python, tmp_path):
    good = [p.read_text(encoding="utf-8") for p in GOLDEN]
    bad = [p.read_text(encoding="utf-8") for p in SYNTAX_ERRORS + STRUCTURE_ERRORS]
    verdicts = gbnf_verdicts(llama_python, export("gbnf"), good + bad, tmp_path)
    rejected_golden = [p.stem for p, ok in zip(GOLDEN, verdicts[: len(good)], strict=True) if not ok]
    accepted_errors = [
        p.stem for p, ok in zip(SYNTAX_ERRORS + STRUCTURE_ERRORS, verdicts[len(good) :], strict=True) if ok
    ]
    assert rejected_golden == [] and accepted_errors == []


# ── the scoped grammar ────────────────────────────────────────────────────────────────────────

INST = GeometryType(frozenset({"instances"}), frozenset({"mesh"}))
DEFINITIONS = {  # how a scope entry of each type is written, so the sampled line can be compiled
    FLOAT: "in {n} = 1.0 [0, 10]",
    INT: "in {n} = 4 [1, 10]",
    BOOL: "in {n} = true",
    VECTOR: "{n} = (1, 2, 3)",
    MESH: "{n} = cube()",
    CURVE: "{n} = curve_circle()",
    INST: "{n} = instance(curve_circle(), cube())",
}
names = st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True).filter(lambda n: n not in RESERVED)
scopes = st.dictionaries(names, st.sampled_from(list(DEFINITIONS)), max_size=6)


def _program(scope: dict, line: str) -> str:
    head = "".join(DEFINITIONS[t].format(n=n) + "\n" for n, t in scope.items())
    return head + line + ("" if line.startswith("out ") else "out cube()\n")


def _scope(types: dict) -> Scope:
    dynamic = frozenset(n for n, t in types.items() if t in (FLOAT, INT, BOOL))
    return Scope(types, dynamic, frozenset(types))


# What the grammar leaves to the compiler's check of each line: values, not types or names.
VALUE_CODES = {"PCG030", "PCG031", "PCG032"}


@settings(max_examples=40, deadline=None, derandomize=True, phases=[Phase.generate])
@given(scope=scopes, seed=st.integers(0, 2**32 - 1))
def test_scoped_lines_type_check(scope, seed):
    grammar = line_grammar(_scope(scope))
    rng = random.Random(seed)
    for _ in range(5):
        line = sample(grammar, rng, budget=5)
        try:
            lower_source(Source(_program(scope, line), "t.pcg"))  # the type checker, every name resolved
        except PCGError as err:
            if not set(err.codes) <= VALUE_CODES:
                pytest.fail(f"the scoped grammar admitted {line!r}:\n{err.render()}")


@settings(max_examples=40, deadline=None, derandomize=True, phases=[Phase.generate])
@given(scope=scopes, seed=st.integers(0, 2**32 - 1))
def test_strict_scoped_lines_pass_every_check(scope, seed):
    grammar = line_grammar(_scope(scope), strict=True)
    rng = random.Random(seed)
    for _ in range(5):
        line = sample(grammar, rng, budget=5)
        try:
            check_source(Source(_program(scope, line), "t.pcg"))
        except PCGError as err:
            pytest.fail(f"the strict grammar admitted {line!r}:\n{err.render()}")


def _lark_line(scope: dict, strict: bool = False) -> Lark:
    return Lark(line_grammar(_scope(scope), strict=strict).lark(), parser="earley", lexer="dynamic")


SCOPE = {"height": FLOAT, "legs": INT, "seat": MESH, "outline": CURVE}
UNDEFINED = [
    "out join(seat, ghost)\n",  # a name never defined
    "top = cube(size=(width, 1, 1))\n",
    "x = height + depth\n",
    "out T(seat, 0, 0, lift)\n",
    "y = ghost\n",
]
MISTYPED = [
    "out fill(seat)\n",  # fill takes a curve; seat is a mesh
    "out extrude(outline, 0.1)\n",  # extrude takes a mesh
    "p = cylinder(vertices=height)\n",  # a float where an int goes
    "p = cube(bogus=1)\n",  # not one of cube's arguments
    'p = cylinder(fill="square")\n',  # not one of the option's choices
    "seat = cube()\n",  # redefines a name
    "cube = cylinder()\n",  # a function's name
    "in out = 1.0\n",  # a keyword
    "p = cube(size=1, size=2)\n",  # an argument twice
]
ADMITTED = [
    "out join(seat, outline)\n",
    "top = cube(size=(height, 1, 0.05)) |> T(0, 0, height)\n",
    "legs_ring = instance(outline, cylinder(radius=0.02, depth=height), rotation=(0, 0, 90))\n",
    "n2 = legs * 2 + 1\n",
    'in arms_on = true "Arms" @arms\n',
    "out outline |> fillet(radius=0.1, count=4) |> fill |> extrude(height)\n",
]


@pytest.fixture(scope="module")
def scoped_parser() -> Lark:
    return _lark_line(SCOPE)


@pytest.mark.parametrize("line", UNDEFINED + MISTYPED)
def test_scoped_grammar_refuses(scoped_parser, line):
    assert not _lark_accepts(scoped_parser, line)


@pytest.mark.parametrize("line", ADMITTED)
def test_scoped_grammar_admits(scoped_parser, line):
    assert _lark_accepts(scoped_parser, line)
    check_source(Source(_program(SCOPE, line), "t.pcg"))


def test_scoped_grammar_in_llama_cpp_never_admits_an_undefined_name(llama_python, tmp_path):
    grammar = line_grammar(_scope(SCOPE)).gbnf()
    verdicts = gbnf_verdicts(llama_python, grammar, UNDEFINED + MISTYPED + ADMITTED, tmp_path)
    assert verdicts == [False] * len(UNDEFINED + MISTYPED) + [True] * len(ADMITTED)


def test_dead_alternatives_are_pruned():
    # No node makes points: a grammar offering a points-typed value could strand the decoder.
    g = line_grammar(_scope({"seat": MESH}))
    assert not any(name.startswith("e-points") or name.startswith("g-atom-points") for name, _ in g.rules)
    assert Grammar.of(g.rules and dict(g.rules), g.rules[0][0]).gbnf() == g.gbnf()


def test_a_scoped_grammar_over_many_names_does_not_crash_llama_cpp(llama_python):
    """The line grammar once spelled `[a-z0-9_]{0,k}` inline at every node of the trie that keeps a
    new name from being a taken one; over these five names (those of a chair the tuned model was
    writing) llama.cpp's server died of SIGSEGV on its first token, 7 times in 80 scoped prompts of
    the fine-tuning comparison. The remainders are shared rules now (cfg.excluding)."""
    from proc3d.llm.client import Client
    from proc3d.llm.local import local_server

    taken = ["length_to_depth", "legs_to_height", "back_to_front", "seat_width", "seat_depth"]
    head = "".join(f'in {n} = 0.5276 "{n}" @seat\n' for n in taken)
    grammar = line_grammar(_scope(dict.fromkeys(taken, FLOAT))).gbnf()
    prompt = f"<|im_start|>user\na lounge chair<|im_end|>\n<|im_start|>assistant\n{head}"
    with local_server(quiet=True) as endpoint:
        line = Client(endpoint).complete(prompt, 64, grammar).text
    check_source(Source(head + line + ("" if line.startswith("out ") else "out cube()\n"), "line.pcg"))
