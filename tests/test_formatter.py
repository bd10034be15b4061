"""`pcgc fmt`: canonical, idempotent, comment-preserving; format → parse gives the same tree."""

from __future__ import annotations

from conftest import EXAMPLES
from hypothesis import given, settings
from hypothesis import strategies as st

from proc3d import parse
from proc3d.lang import ast
from proc3d.lang.formatter import expr as format_expr
from proc3d.lang.formatter import format_source


def test_canonical_spacing_and_parentheses():
    src = (
        'in w=2.0[0.5,5]"Width"@top\n'
        "x=(w+1)*2-(3-w)  -  -w**-2\n"
        "y = cube(size = x,vertices_x=3)|>T(0,0 ,1)|>   fill\n"
        "out   join( x,y )\n"
    )
    assert format_source(src) == (
        'in w = 2.0 [0.5, 5] "Width" @top\n'
        "x = (w + 1) * 2 - (3 - w) - -w ** -2\n"
        "y = cube(size=x, vertices_x=3) |> T(0, 0, 1) |> fill\n"
        "out join(x, y)\n"
    )


def test_comments_and_blank_lines_are_kept():
    src = (
        "# a table\n\n\n\nin w = 1.0  # width\n# legs below\nlegs = cube(\n  size=w,  # inside\n)\n\nout legs # done\n"
    )
    assert format_source(src) == (
        "# a table\n\nin w = 1.0  # width\n# legs below\n# inside\nlegs = cube(size=w)\n\nout legs  # done\n"
    )


def test_idempotent_on_the_examples():
    for path in EXAMPLES:
        text = path.read_text()
        once = format_source(text)
        assert format_source(once) == once, path.name
        assert once == text, f"{path.name} is not formatted: run pcgc fmt"
        assert parse(once).statements == parse(text).statements


# ── property: any tree prints to text that parses back to the same tree ───────────────────────

NAMES = st.sampled_from(["a", "b", "leg_height", "_x1", "inner", "notch", "outline"])
NUMBERS = st.one_of(
    st.integers(0, 10**6).map(str),
    st.floats(0, 1e6, allow_nan=False, allow_infinity=False).map(repr),
    st.sampled_from(["0.5", ".5", "1e3", "2.5E-2", "10."]),
)


def _span() -> ast.Span:
    return ast.Span(1, 1, 1, 2)


def leaves() -> st.SearchStrategy[ast.Expr]:
    return st.one_of(
        NUMBERS.map(lambda t: ast.Number(t, span=_span())),
        st.booleans().map(lambda b: ast.Bool(b, span=_span())),
        NAMES.map(lambda n: ast.Name(n, span=_span())),
    )


def extend(children: st.SearchStrategy[ast.Expr]) -> st.SearchStrategy[ast.Expr]:
    s = _span()
    binop = st.builds(
        lambda op, a, b: ast.BinOp(op, a, b, span=s),
        st.sampled_from(["+", "-", "*", "/", "%", "**", "and", "or", "<", "==", ">="]),
        children,
        children,
    )
    unary = st.builds(lambda op, a: ast.UnaryOp(op, a, span=s), st.sampled_from(["-", "not"]), children)
    vector = st.builds(lambda x, y, z: ast.Vector(x, y, z, span=s), children, children, children)
    attr = st.builds(lambda v, n: ast.Attr(v, n, span=s, name_span=s), children, st.sampled_from("xyz"))
    call = st.builds(
        lambda f, args, kws: ast.Call(
            f, tuple(args), tuple(ast.Keyword(k, v, span=s) for k, v in kws), span=s, func_span=s
        ),
        st.sampled_from(["cube", "T", "join", "fill"]),
        st.lists(children, max_size=3),
        st.lists(st.tuples(st.sampled_from(["size", "radius"]), children), max_size=1),
    )
    pipe = st.builds(
        lambda left, f, args: ast.Pipe(left, ast.Call(f, (left, *args), (), span=s, func_span=s), False, span=s),
        children,
        st.sampled_from(["T", "fillet"]),
        st.lists(children, max_size=2),
    )
    return st.one_of(binop, unary, vector, attr, call, pipe)


EXPRS = st.recursive(leaves(), extend, max_leaves=8)


@settings(max_examples=300, deadline=None)
@given(EXPRS)
def test_print_then_parse_is_identity(e: ast.Expr):
    text = f"x = {format_expr(e)}\n"
    (stmt,) = parse(text).statements
    assert isinstance(stmt, ast.Assign)
    assert stmt.value == e
    assert format_source(text) == text
