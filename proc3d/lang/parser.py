"""Text → AST. Lark (LALR, positions kept) does the parsing; this module maps its errors to diagnostics."""

from __future__ import annotations

import functools
import os
import re
import threading
from collections.abc import Iterator
from typing import Any

from lark import Lark, Token, Transformer, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken, VisitError

from proc3d.diagnostics import Diagnostics, Source, Span, source_lines, too_deep
from proc3d.lang import ast
from proc3d.lang.statements import parse_statements

# A hand-written PCG file is a few KB; `pcgc extract` of a large PartNet shape writes up to about
# 70 KB (a parameter block per part). Up to this size checking takes under 1.5 s and every target
# under 2 s on 2 slow cores (at 128 KiB the slowest target took 2.2 s: docs/benchmarks.md,
# "Budgets"); beyond it the input is refused unread, from a file, a pipe or the API alike.
MAX_SOURCE_BYTES = 96 * 1024
BY_STATEMENT_CHARS = 32 * 1024  # up to this size, parse statement by statement and remember them
MAX_SYNTAX_ERRORS = 20
REPARSE_BUDGET = 256 * 1024  # characters parsed in all, over the re-parses of error recovery
_BRACKETS = {"LPAR": 1, "LSQB": 1, "RPAR": -1, "RSQB": -1}
KEYWORDS = {k: k.upper() for k in ("in", "out", "true", "false", "and", "or", "not")}

# How Lark's terminal names read in a message.
_TOKEN_WORDS = {
    "NAME": "a name",
    "NUMBER": "a number",
    "STRING": "a string",
    "LPAR": "'('",
    "RPAR": "')'",
    "LSQB": "'['",
    "RSQB": "']'",
    "COMMA": "','",
    "EQUAL": "'='",
    "_NL": "end of line",
    "$END": "end of file",
    "COMP_OP": "a comparison",
    "ADD_OP": "'+' or '-'",
    "MUL_OP": "'*', '/' or '%'",
    "MINUS": "'-'",
    "DOT": "'.'",
    "AT": "'@'",
    "IN": "'in'",
    "OUT": "'out'",
    "TRUE": "'true'",
    "FALSE": "'false'",
    "NOT": "'not'",
    "AND": "'and'",
    "OR": "'or'",
    "PIPE": "'|>'",
    "POW": "'**'",
}


_open_brackets = threading.local()  # the post-lexer's open brackets, read when reporting an error
_first_line = threading.local()  # the line a piece of text starts on (statements.py), 1 for a whole text


class _BracketNewlines:
    """Post-lexer: newlines inside () and [] do not end a statement, so a long call may wrap."""

    always_accept = ("_NL",)

    def process(self, stream: Iterator[Token]) -> Iterator[Token]:
        stack: list[Token] = []
        _open_brackets.stack = stack
        below = getattr(_first_line, "line", 1) - 1
        for tok in stream:
            if below and tok.line is not None and tok.end_line is not None:
                tok.line += below  # a statement parsed alone, at its place in the program
                tok.end_line += below
            if tok.type == "NAME" and tok.value in KEYWORDS:
                # The contextual lexer reads a keyword as a NAME where no keyword fits (`in out = 1`);
                # give it back its keyword type so the parser refuses it.
                tok = Token.new_borrow_pos(KEYWORDS[tok.value], tok.value, tok)
            if tok.type == "_NL" and stack:
                continue
            step = _BRACKETS.get(tok.type, 0)
            if step > 0:
                stack.append(tok)
            elif step < 0 and stack:
                stack.pop()
            yield tok


def _unclosed_bracket(tok: Token) -> Token | None:
    """The bracket left open on an earlier line, when an error token comes after it."""
    stack: list[Token] = getattr(_open_brackets, "stack", [])
    if stack and (tok.line is None or (stack[-1].line or 0) < tok.line):
        return stack[-1]
    return None


@functools.cache
def _lark() -> Lark:
    return Lark.open(
        "pcg.lark",
        rel_to=__file__,
        parser="lalr",
        lexer="contextual",
        keep_all_tokens=True,
        postlex=_BracketNewlines(),
        maybe_placeholders=True,
        cache=_cache_path(),
    )


def _cache_path() -> str | bool:
    # Lark's grammar cache turns ~40 ms of LALR table building into a pickle load. It lives beside the
    # user's other caches; a read-only home just falls back to building the tables.
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    folder = os.path.join(base, "proc3d")
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError:
        return False
    return os.path.join(folder, "pcg-lark-1.3.1.cache") if os.access(folder, os.W_OK) else False


def _tok_span(tok: Token) -> Span:
    assert tok.line is not None and tok.column is not None
    assert tok.end_line is not None and tok.end_column is not None
    return Span(tok.line, tok.column, tok.end_line, tok.end_column)


def _extent(item: Any) -> Span | None:
    if isinstance(item, Token):
        return _tok_span(item)
    if isinstance(item, ast.Node):
        return item.span
    if isinstance(item, tuple | list):
        spans = [s for s in map(_extent, item) if s is not None]
        return spans[0].merge(spans[-1]) if spans else None
    return None


def _span(children: list[Any]) -> Span:
    """The span of a rule: from its first child to its last, punctuation included.

    Lark's propagate_positions would do this, at twice the cost of the whole parse; with
    keep_all_tokens the children already hold every token, so the span is two lookups."""
    spans = [s for s in map(_extent, children) if s is not None]
    return spans[0].merge(spans[-1])


_VALUE_TOKENS = frozenset({"NAME", "NUMBER", "STRING", "COMP_OP", "ADD_OP", "MUL_OP"})


def _vals(children: list[Any]) -> list[Any]:
    """Children without punctuation and keywords (kept by keep_all_tokens only for spans)."""
    return [c for c in children if not (isinstance(c, Token) and c.type not in _VALUE_TOKENS)]


def _unescape(lexeme: str) -> str:
    body = lexeme[1:-1]
    out, i = [], 0
    while i < len(body):
        ch = body[i]
        if ch == "\\":
            nxt = body[i + 1]
            out.append({"n": "\n", "t": "\t"}.get(nxt, nxt))
            i += 2
        else:
            out.append(ch)
            i += 1
    return "".join(out)


def _string(tok: Token) -> ast.String:
    return ast.String(_unescape(str(tok)), span=_tok_span(tok))


class _ToAst(Transformer[Token, Any]):
    def start(self, c: list[Any]) -> tuple[ast.Stmt, ...]:
        return tuple(x for x in c if isinstance(x, ast.Param | ast.Assign | ast.Output))

    def param(self, c: list[Any]) -> ast.Param:
        name, default, rng, labels, group = _vals(c)
        label, desc = labels or (None, None)
        bounds = _vals(list(rng)) if rng else None
        return ast.Param(
            str(name),
            default,
            (bounds[0], bounds[1]) if bounds else None,
            _string(label) if label else None,
            _string(desc) if desc else None,
            str(group[1]) if group else None,
            span=_span(c),
            name_span=_tok_span(name),
        )

    def range(self, c: list[Any]) -> tuple[Any, ...]:
        return tuple(c)  # with its brackets, so the statement's span reaches the ']'; param() unpacks

    def labels(self, c: list[Any]) -> tuple[Token | None, Token | None]:
        return (c[0], c[1])

    def group(self, c: list[Token]) -> tuple[Token, Token]:
        return (c[0], c[1])  # ('@', NAME): both, so the span covers the '@'

    def assign(self, c: list[Any]) -> ast.Assign:
        name, value = _vals(c)
        return ast.Assign(str(name), value, span=_span(c), name_span=_tok_span(name))

    def output(self, c: list[Any]) -> ast.Output:
        (value,) = _vals(c)
        return ast.Output(value, span=_span(c))

    def pipe(self, c: list[Any]) -> ast.Pipe:
        left, (call, bare) = _vals(c)
        target = ast.Call(call.func, (left, *call.args), call.kwargs, span=_span(c), func_span=call.func_span)
        return ast.Pipe(left, target, bare, span=_span(c))

    def target_call(self, c: list[Any]) -> tuple[ast.Call, bool]:
        return self.call(c), False

    def target_name(self, c: list[Token]) -> tuple[ast.Call, bool]:
        return ast.Call(str(c[0]), (), (), span=_span(c), func_span=_tok_span(c[0])), True

    def call(self, c: list[Any]) -> ast.Call:
        name, arguments = _vals(c)
        items = arguments or []
        args = tuple(a for a in items if not isinstance(a, ast.Keyword))
        kwargs = tuple(a for a in items if isinstance(a, ast.Keyword))
        return ast.Call(str(name), args, kwargs, span=_span(c), func_span=_tok_span(name))

    def arguments(self, c: list[Any]) -> list[Any]:
        return _vals(c)

    def kwarg(self, c: list[Any]) -> ast.Keyword:
        name, value = _vals(c)
        return ast.Keyword(str(name), value, span=_span(c))

    def or_op(self, c: list[Any]) -> ast.BinOp:
        a, b = _vals(c)
        return ast.BinOp("or", a, b, span=_span(c))

    def and_op(self, c: list[Any]) -> ast.BinOp:
        a, b = _vals(c)
        return ast.BinOp("and", a, b, span=_span(c))

    def not_op(self, c: list[Any]) -> ast.UnaryOp:
        (a,) = _vals(c)
        return ast.UnaryOp("not", a, span=_span(c))

    def binop(self, c: list[Any]) -> ast.BinOp:
        a, op, b = _vals(c)
        return ast.BinOp(str(op), a, b, span=_span(c))

    compare = binop  # `a < b` is a binary operation like `a + b`; the grammar only ranks it lower

    def pow(self, c: list[Any]) -> ast.BinOp:
        a, b = _vals(c)
        return ast.BinOp("**", a, b, span=_span(c))

    def neg(self, c: list[Any]) -> ast.UnaryOp:
        (a,) = _vals(c)
        return ast.UnaryOp("-", a, span=_span(c))

    def attr(self, c: list[Any]) -> ast.Attr:
        value, name = _vals(c)
        return ast.Attr(value, str(name), span=_span(c), name_span=_tok_span(name))

    def number(self, c: list[Token]) -> ast.Number:
        return ast.Number(str(c[0]), span=_span(c))

    def true(self, c: list[Any]) -> ast.Bool:
        return ast.Bool(True, span=_span(c))

    def false(self, c: list[Any]) -> ast.Bool:
        return ast.Bool(False, span=_span(c))

    def string(self, c: list[Token]) -> ast.String:
        return _string(c[0])

    def name(self, c: list[Token]) -> ast.Name:
        return ast.Name(str(c[0]), span=_span(c))

    def vector(self, c: list[Any]) -> ast.Vector:
        x, y, z = _vals(c)
        return ast.Vector(x, y, z, span=_span(c))

    def __default__(self, data: Any, children: list[Any], meta: Any) -> Any:
        # `?atom: "(" expr ")"` keeps its parentheses under keep_all_tokens: unwrap to the expression.
        vals = _vals(children)
        return vals[0] if len(vals) == 1 else children


def _describe_expected(expected: set[str]) -> str:
    words = sorted({_TOKEN_WORDS.get(e, e.lower()) for e in expected})
    if len(words) > 6:
        words = [*words[:6], "…"]
    return ", ".join(words)


def _token_text(tok: Token) -> str:
    if tok.type == "$END":
        return "end of file"
    if tok.type == "_NL":
        return "end of line"
    return f"'{tok}'"


def _syntax_diag(err: UnexpectedInput, source: Source, diags: Diagnostics) -> int:
    """Record one syntax error; return the line it is on (0 at end of file)."""
    if isinstance(err, UnexpectedCharacters):
        assert err.line is not None and err.column is not None and err.pos_in_stream is not None
        ch = source.text[err.pos_in_stream] if err.pos_in_stream < len(source.text) else "?"
        span = Span.point(err.line, err.column)
        rest = source.line_text(err.line)[err.column - 1 :]
        bad_escape = next((m for m in re.finditer(r"\\(.)", rest) if m.group(1) not in '"\\nt'), None)
        if ch == '"' and '"' in rest[1:] and bad_escape is not None:
            diags.error(
                "PCG003",
                f"unknown escape '\\{bad_escape.group(1)}' in a string",
                Span.point(err.line, err.column + bad_escape.start()),
                'the escapes are \\" \\\\ \\n and \\t',
            )
        elif ch == '"':
            diags.error("PCG003", "unterminated string", span, 'close the string with " on the same line')
        elif ch == "'":
            diags.error("PCG002", 'unexpected character "\'"', span, 'strings use double quotes: "like this"')
        else:
            diags.error(
                "PCG002",
                f"unexpected character {ch!r}",
                span,
                "names are letters, digits and '_'; operators are + - * / % ** |>",
            )
        return err.line
    assert isinstance(err, UnexpectedToken | UnexpectedEOF)
    tok = err.token if isinstance(err, UnexpectedToken) else Token("$END", "")
    expected = set(err.expected) if isinstance(err, UnexpectedToken) else set()
    opened = _unclosed_bracket(tok)
    if opened is not None:
        closer = ")" if opened.type == "LPAR" else "]"
        diags.error(
            "PCG001",
            f"'{opened}' is never closed",
            _tok_span(opened),
            f"close it with '{closer}' on line {opened.line}, or before the next statement",
        )
        return 0
    if tok.type == "$END" or tok.line is None:
        lines = source.lines or [""]
        span = Span.point(len(lines), len(lines[-1]) + 1)
        line = 0
    else:
        span = _tok_span(tok)
        if tok.type == "_NL":
            span = Span.point(span.line, span.col)
        line = tok.line
    if tok.type in ("_NL", "$END") and expected & {"NAME", "NUMBER", "LPAR"}:
        message, hint = "expected an expression", "finish the statement on this line"
    elif tok.type in ("_NL", "$END") and "RPAR" in expected:
        message, hint = "unclosed '('", "add the missing ')'"
    elif tok.type == "COMP_OP" and "COMP_OP" not in expected:
        message, hint = "comparisons do not chain", "write (a < b) and (b < c)"
    elif tok.type in KEYWORDS.values() and tok.type not in expected and str(tok) in ("in", "out"):
        message = f"unexpected '{tok}'"
        hint = "one statement per line" if tok.column and tok.column > 1 else "a statement cannot start here"
        if expected == {"NAME"}:
            message, hint = f"'{tok}' is a keyword and cannot be a name", "choose another name"
    elif tok.type in KEYWORDS.values() and "NAME" in expected and tok.type not in expected:
        message, hint = f"'{tok}' is a keyword and cannot be a name", "choose another name"
    elif expected and expected <= {"_NL", "$END"}:
        message, hint = f"unexpected {_token_text(tok)} after a complete statement", "one node per line"
    elif "_NL" in expected and tok.type in ("NAME", "NUMBER", "STRING", "LPAR"):
        message = f"unexpected {_token_text(tok)}: the statement already ends here"
        hint = "one statement per line; or is an operator or a comma missing?"
    elif tok.type == "EQUAL" and "COMP_OP" in expected:
        message, hint = "unexpected '='", "use '==' to compare; a statement is `name = expression`"
    else:
        message = f"unexpected {_token_text(tok)}"
        hint = f"expected {_describe_expected(expected)}" if expected else "check the statement"
        if expected & {"IN", "OUT", "NAME"} and line and source.line_text(line).lstrip() and tok.column == 1:
            hint = "a statement is `name = expression`, `in name = default` or `out expression`"
    diags.error("PCG001", message, span, hint)
    return line


def parse(text: str, filename: str = "<input>") -> ast.Module:
    """Parse PCG text. Raises PCGError carrying every syntax error found (recovering line by line)."""
    source = Source(text, filename)
    text = source.text  # without a byte-order mark
    # Statement by statement, remembered (statements.py): for programs of an editable size. A big
    # one is parsed whole, so a failing piece never makes its worst case (a deep nesting) parse twice.
    known = parse_statements(text, _parse_piece) if len(text) <= BY_STATEMENT_CHARS else None
    if known is not None:
        return ast.Module(known, tuple(_scan_comments(text)), filename)
    diags = Diagnostics(source)
    comments: list[ast.Comment] = []
    work = text
    # Each error is recovered from by parsing again with its line blanked. That costs a whole parse
    # per error, so the re-parses share a budget of characters: a small file reports up to
    # MAX_SYNTAX_ERRORS errors, one at the size limit its first two, and checking stays linear.
    attempts = max(2, min(MAX_SYNTAX_ERRORS, REPARSE_BUDGET // max(len(text), 1)))
    for _ in range(attempts):
        comments.clear()
        try:
            tree = _lark().parse(work, on_error=None)
            break
        except UnexpectedInput as err:
            line = _syntax_diag(err, source, diags)
            if line == 0:
                break
            work = _blank_line(work, line)
    else:
        diags.raise_if_errors()
    diags.raise_if_errors()
    statements = []
    to_ast = _ToAst()
    for stmt in tree.children:  # one at a time, so a statement nested too deeply is named
        if not isinstance(stmt, Tree):
            continue  # the newlines between statements
        try:
            statements.append(to_ast.transform(stmt))
        except (RecursionError, VisitError) as err:
            if isinstance(err, VisitError) and not isinstance(err.orig_exc, RecursionError):
                raise
            diags.add(too_deep(_tree_span(stmt)))
    diags.raise_if_errors()
    comments = list(_scan_comments(text))
    return ast.Module(tuple(statements), tuple(comments), filename)


def _parse_piece(piece: str, line: int) -> tuple[ast.Stmt, ...] | None:
    """One statement's text, starting on `line`; None if it does not parse or nests too deeply:
    the whole-text parse then says why."""
    _first_line.line = line
    try:
        tree = _lark().parse(piece, on_error=None)
        return tuple(_ToAst().transform(stmt) for stmt in tree.children if isinstance(stmt, Tree))
    except (UnexpectedInput, RecursionError, VisitError):
        return None
    finally:
        _first_line.line = 1


def _tree_span(tree: Tree[Token]) -> Span | None:
    """A parse tree's span from its first and last tokens, found without recursion (it is deep)."""

    def edge(last: bool) -> Token | None:
        node: Tree[Token] | Token | None = tree
        while isinstance(node, Tree):
            kids = [c for c in node.children if c is not None]
            if not kids:
                return None
            node = kids[-1 if last else 0]
        return node

    first, end = edge(False), edge(True)
    if first is None or end is None:
        return None
    return _tok_span(first).merge(_tok_span(end))


def _blank_line(text: str, line: int) -> str:
    # Keep line numbers: replace the bad line's characters with spaces.
    lines = text.split("\n")
    if 0 < line <= len(lines):
        lines[line - 1] = " " * len(lines[line - 1])
    return "\n".join(lines)


def _scan_comments(text: str) -> Iterator[ast.Comment]:
    # Lark ignores comments, so the formatter finds them here: '#' outside a string, to end of line.
    for lineno, line in enumerate(source_lines(text), 1):
        in_string = escaped = False
        for col, ch in enumerate(line):
            if in_string:
                if escaped:
                    escaped = False
                elif ch == "\\":
                    escaped = True
                elif ch == '"':
                    in_string = False
            elif ch == '"':
                in_string = True
            elif ch == "#":
                yield ast.Comment(lineno, col + 1, line[col:].rstrip())
                break


def read_source(path: str) -> Source:
    """Read a .pcg file as a Source, turning every way a file can be bad into a diagnostic."""
    diags = Diagnostics(Source("", path))
    try:
        size = os.path.getsize(path)
        if size > MAX_SOURCE_BYTES:
            _too_large(diags, f"{size} bytes")
        with open(path, "rb") as fh:
            data = fh.read(MAX_SOURCE_BYTES + 1)
        if len(data) > MAX_SOURCE_BYTES:  # a pipe or a device reports no size up front
            _too_large(diags, f"more than {MAX_SOURCE_BYTES} bytes")
    except IsADirectoryError:
        diags.error("PCG004", f"cannot read '{path}': it is a directory", None, "pass a .pcg file")
    except FileNotFoundError:
        diags.error("PCG004", f"cannot read '{path}': no such file", None, "check the path")
    except OSError as err:
        diags.error("PCG004", f"cannot read '{path}': {err.strerror}", None, "check the file's permissions")
    diags.raise_if_errors()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data[: err.start].count(b"\n") + 1
        col = len(data[data.rfind(b"\n", 0, err.start) + 1 : err.start].decode("utf-8", "replace")) + 1
        if line == 1 and data.startswith(b"\xef\xbb\xbf"):
            col -= 1  # Source drops the byte-order mark, and columns count from after it
        diags = Diagnostics(Source(data.decode("utf-8", "replace"), path))  # to show the line
        diags.error(
            "PCG005",
            f"file is not valid UTF-8 (byte 0x{data[err.start]:02x})",
            Span.point(line, col),
            "save the file as UTF-8",
        )
        diags.raise_if_errors()
    source = Source(text, path)
    nul = source.text.find("\x00")
    if nul >= 0:
        line = source.text.count("\n", 0, nul) + 1
        diags = Diagnostics(source)
        diags.error(
            "PCG005",
            "file contains NUL bytes; it is not a text file",
            Span.point(line, nul - source.text.rfind("\n", 0, nul)),
            "pass a .pcg file",
        )
        diags.raise_if_errors()
    return source


def _too_large(diags: Diagnostics, size: str) -> None:
    diags.error(
        "PCG006",
        f"the program is too large ({size}; the limit is {MAX_SOURCE_BYTES} bytes)",
        Span.point(1, 1),  # the whole file: where it starts
        "a PCG program is a few kilobytes; is this the right file? Split a generated one into parts",
    )
    diags.raise_if_errors()


def parse_source(source: Source) -> ast.Module:
    if len(source.text) > MAX_SOURCE_BYTES or len(source.text.encode("utf-8", "surrogatepass")) > MAX_SOURCE_BYTES:
        _too_large(Diagnostics(source), f"{len(source.text.encode('utf-8', 'surrogatepass'))} bytes")
    if not source.text.strip():
        diags = Diagnostics(source)
        diags.error("PCG007", "the program is empty", Span.point(1, 1), "a program needs at least `out <geometry>`")
        diags.raise_if_errors()
    return parse(source.text, source.filename)
