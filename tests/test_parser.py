"""The grammar and the AST: statements, precedence, wrapping, comments, syntax errors."""

from __future__ import annotations

import pytest
from conftest import ROOT

from proc3d import PCGError, parse
from proc3d.lang import ast


def only_expr(src: str) -> ast.Expr:
    (stmt, *_) = parse(src).statements
    assert isinstance(stmt, ast.Assign)
    return stmt.value


def test_statements_and_params():
    m = parse('in w = 2.0 [0.5, 5] "Width" "How wide" @top\nin on = true\nx = cube()\nout x\n')
    p, q, a, o = m.statements
    assert isinstance(p, ast.Param) and p.name == "w" and p.group == "top"
    assert p.label and p.label.value == "Width" and p.description and p.description.value == "How wide"
    assert p.range is not None and isinstance(p.range[0], ast.Number) and p.range[0].text == "0.5"
    assert isinstance(q, ast.Param) and q.range is None and q.label is None
    assert isinstance(a, ast.Assign) and isinstance(o, ast.Output)


def test_precedence_follows_python():
    e = only_expr("x = -2 ** 2 + a * b - c / d % e\n")
    # ((-(2**2)) + (a*b)) - ((c/d) % e)
    assert isinstance(e, ast.BinOp) and e.op == "-"
    left, right = e.left, e.right
    assert isinstance(left, ast.BinOp) and left.op == "+"
    assert isinstance(left.left, ast.UnaryOp) and isinstance(left.left.operand, ast.BinOp)
    assert left.left.operand.op == "**"
    assert isinstance(right, ast.BinOp) and right.op == "%"


def test_logic_and_comparison_precedence():
    e = only_expr("x = not a < 1 and b or c\n")
    assert isinstance(e, ast.BinOp) and e.op == "or"
    assert isinstance(e.left, ast.BinOp) and e.left.op == "and"
    assert isinstance(e.left.left, ast.UnaryOp) and e.left.left.op == "not"
    assert isinstance(e.left.left.operand, ast.BinOp) and e.left.left.operand.op == "<"


def test_pipe_passes_left_as_first_argument():
    e = only_expr("x = rectangle() |> fillet(radius=0.1) |> fill\n")
    assert isinstance(e, ast.Pipe) and e.bare and e.target.func == "fill"
    inner = e.target.args[0]
    assert isinstance(inner, ast.Pipe) and inner.target.func == "fillet"
    assert [k.name for k in inner.target.kwargs] == ["radius"]
    assert isinstance(inner.target.args[0], ast.Call) and inner.target.args[0].func == "rectangle"


def test_vector_literal_attr_and_parens():
    e = only_expr("x = (1, 2, a).y + (b)\n")
    assert isinstance(e, ast.BinOp) and isinstance(e.left, ast.Attr) and e.left.name == "y"
    assert isinstance(e.left.value, ast.Vector) and isinstance(e.right, ast.Name)


def test_newlines_inside_brackets_do_not_end_a_statement():
    m = parse("x = cube(\n  size=(1,\n        2, 3),\n)\nout x\n")
    assert len(m.statements) == 2
    assert m.statements[0].span.line == 1 and m.statements[0].span.end_line == 4


def test_comments_are_collected_with_positions():
    m = parse('# head\nx = cube()  # tail "quoted"\ny = "a # not a comment"\nout x\n', "t.pcg")
    assert [(c.line, c.text) for c in m.comments] == [(1, "# head"), (2, '# tail "quoted"')]


def test_string_escapes():
    m = parse('in a = 1.0 "say \\"hi\\"\\n\\\\"\nout cube(size=a)\n')
    p = m.statements[0]
    assert isinstance(p, ast.Param) and p.label is not None and p.label.value == 'say "hi"\n\\'


def test_keywords_are_not_names_but_prefixes_are():
    m = parse("inner = 1\noutline = inner\nnotch = outline\nout cube()\n")
    assert [s.name for s in m.statements if isinstance(s, ast.Assign)] == ["inner", "outline", "notch"]
    with pytest.raises(PCGError) as err:
        parse("in = 1\n")
    assert err.value.codes == ["PCG001"]


def test_several_syntax_errors_in_one_run():
    with pytest.raises(PCGError) as err:
        parse("a = cube() cube()\nb = $\nc = (1, 2)\nout a\n")
    assert err.value.codes == ["PCG001", "PCG002", "PCG001"]
    assert [d.span.line for d in err.value.diagnostics if d.span] == [1, 2, 3]


def test_non_ascii_identifiers_are_rejected():
    with pytest.raises(PCGError) as err:
        parse("größe = 1\n")
    assert err.value.codes == ["PCG002"]


def test_unclosed_bracket_points_at_the_opening():
    with pytest.raises(PCGError) as err:
        parse("a = cube(size=1\nout a\n")
    (d,) = err.value.diagnostics
    assert d.code == "PCG001" and d.span is not None and (d.span.line, d.span.col) == (1, 9)
    assert "never closed" in d.message


def test_error_recovery_reparses_within_a_budget(monkeypatch):
    # Each recovered syntax error costs a whole parse: a large file gets few of them (linear time),
    # a small one reports many. Before them, the statement-by-statement parse (statements.py) tries
    # the pieces up to the first that fails: at most one more pass over the text.
    from proc3d.lang import parser as pcg_parser

    calls = []
    real = pcg_parser._lark

    class Counting:
        def parse(self, text: str, on_error: object = None) -> object:
            calls.append(len(text))
            return real().parse(text, on_error=on_error)

    monkeypatch.setattr(pcg_parser, "_lark", lambda: Counting())
    bad_line = "x = cube($)\n"
    big = (bad_line + "# " + "y" * 10_000 + "\n") * 12 + "out cube()\n"
    with pytest.raises(PCGError):
        pcg_parser.parse(big)
    assert sum(calls) <= pcg_parser.REPARSE_BUDGET + 2 * len(big)
    calls.clear()
    with pytest.raises(PCGError) as err:
        pcg_parser.parse(bad_line * 12 + "out cube()\n")
    assert len(err.value.diagnostics) == 12 and len(calls) == 1 + 13  # the first piece, then 13 whole parses


def _spans(node: object) -> list[object]:
    """Every node type, value and span of a syntax tree, in order (spans do not take part in ==)."""
    import dataclasses

    from proc3d.diagnostics import Span

    if isinstance(node, Span):
        return [node]
    if isinstance(node, tuple):
        return [x for item in node for x in _spans(item)]
    if dataclasses.is_dataclass(node) and not isinstance(node, type):
        return [type(node).__name__, *(x for f in dataclasses.fields(node) for x in _spans(getattr(node, f.name)))]
    return [node]


def _whole(text: str) -> object:
    from proc3d.lang import parser as pcg_parser

    saved = pcg_parser.BY_STATEMENT_CHARS
    pcg_parser.BY_STATEMENT_CHARS = -1  # the whole-text parse only
    try:
        return pcg_parser.parse(text)
    finally:
        pcg_parser.BY_STATEMENT_CHARS = saved


def test_statement_by_statement_gives_the_whole_parse_spans_included():
    from proc3d.lang import parser as pcg_parser

    files = sorted([*ROOT.glob("examples/*.pcg"), *ROOT.glob("tests/golden/*.pcg")])
    assert len(files) >= 30
    for path in files:
        text = path.read_text(encoding="utf-8")
        # As it is, below a new first line, and with blank lines added (the same pieces, moved).
        for variant in (text, "# a new first line\n" + text, text.replace("\n", "\n\n", 3), text + "out cube()\n"):
            whole, pieces = _whole(variant), pcg_parser.parse(variant)
            assert _spans(pieces.statements) == _spans(whole.statements), path  # type: ignore[attr-defined]
            assert pieces.comments == whole.comments  # type: ignore[attr-defined]


def test_a_one_line_edit_parses_only_that_statement(monkeypatch):
    from proc3d.lang import parser as pcg_parser

    text = (ROOT / "examples" / "office_chair.pcg").read_text(encoding="utf-8")
    pcg_parser.parse(text)
    parsed: list[str] = []
    real = pcg_parser._lark

    class Counting:
        def parse(self, piece: str, on_error: object = None) -> object:
            parsed.append(piece)
            return real().parse(piece, on_error=on_error)

    monkeypatch.setattr(pcg_parser, "_lark", lambda: Counting())
    edited = text.replace("in lift = 0.5 [0, 1]", "in lift = 0.25 [0, 1]")
    module = pcg_parser.parse(edited)
    assert len(parsed) == 1 and parsed[0].startswith("in lift = 0.25")
    assert _spans(module.statements) == _spans(_whole(edited).statements)


def test_the_statement_cuts_follow_brackets_strings_comments_and_continuations():
    from proc3d.lang.statements import statement_starts

    text = 'a = f(1,\n  2)\nb = "x # ( not a bracket"  # ( nor this\nc = 1 + \\\n  2\nout g([\n])\n'
    assert [line for _, line in statement_starts(text)] == [1, 3, 4, 6, 8]


def test_the_pipe_and_power_terminals_have_names_in_messages():
    # Lark names a terminal it was given as a bare string __ANON_n, which shifts when the grammar
    # changes; they are named, and every terminal the parser can expect reads as words.
    from proc3d.lang import parser as pcg_parser

    terminals = {t.name for t in pcg_parser._lark().terminals}
    assert {"PIPE", "POW"} <= terminals and not any(t.startswith("__ANON") for t in terminals)
    assert pcg_parser._describe_expected({"PIPE", "POW"}) == "'**', '|>'"
