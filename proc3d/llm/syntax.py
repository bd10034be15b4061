"""The plain PCG grammar for constrained decoding, as `pcgc grammar --format gbnf|lark` exports it.

It is the language of docs/language.md in the one-statement-per-line form that `pcgc fmt` writes
(no calls wrapped over lines, no backslash continuations), made tighter where a decoder needs it:
- every repetition inside a line is bounded (names, strings, numbers, operator chains), because a
  small model fills an unbounded one until max_tokens. Lines and call arguments are not: a bound that
  admits a 500-part program is beyond what llama.cpp's engine expands, and the output is cut at
  max_tokens anyway (the scoped generator bounds its lines itself);
- every line ends with a newline, and a program is its lines followed by exactly one `out` line, so
  a finished program has an output and the decoder knows where to stop;
- keywords are not names, and parameter defaults and ranges are literals (PCG033).
Scopes and types are not in it; the scoped per-line grammars of `scoped.py` add those.
"""

from __future__ import annotations

from proc3d.lang.parser import KEYWORDS
from proc3d.llm.cfg import Chars, Expr, Grammar, Ref, alt, excluding, opt, rep, seq, words

# Bounds of the form 2^k - 1 are spelled by Lark as optional powers of two (cfg._LarkPrinter._up_to).
MAX_NAME = 64  # characters in an identifier
MAX_STRING = 255  # characters in a label, a description or an option value
MAX_DIGITS = 20
MAX_CHAIN = 63  # operators in a row: a + b + …, a |> f |> …
SP = rep(Chars(" \\t"), 0, 8)  # optional blanks between tokens
GAP = rep(Chars(" \\t"), 1, 8)  # required blanks after a keyword

NAME_HEAD, NAME_TAIL = "A-Za-z_", "A-Za-z0-9_"


def lexical_rules() -> dict[str, Expr]:
    """Tokens shared with the scoped grammars."""
    digits = rep(Chars("0-9"), 1, MAX_DIGITS)
    return {
        "name": excluding(NAME_HEAD, NAME_TAIL, MAX_NAME, KEYWORDS),
        "number": seq(
            alt(seq(digits, opt(".", rep(Chars("0-9"), 0, MAX_DIGITS))), seq(".", digits)),
            opt(Chars("eE"), opt(Chars("+\\-")), rep(Chars("0-9"), 1, 3)),
        ),
        "string": seq('"', rep(alt(Chars('"\\\\\\n', negated=True), seq("\\", Chars('"\\\\nt'))), 0, MAX_STRING), '"'),
        "comment": seq("#", rep(Chars("\\n", negated=True), 0, MAX_STRING)),
        "eol": seq(SP, opt(Ref("comment")), opt("\r"), "\n"),
    }


def plain_grammar() -> Grammar:
    name, expr = Ref("name"), Ref("expr")
    signed = seq(opt("-", SP), Ref("number"))
    literal = alt(signed, "true", "false", seq("(", SP, signed, SP, ",", SP, signed, SP, ",", SP, signed, SP, ")"))
    call = Ref("call")
    rules: dict[str, Expr] = {
        "program": seq(rep(Ref("line")), Ref("out_line"), rep(Ref("blank"))),
        "line": alt(Ref("blank"), Ref("param"), Ref("assign")),
        "blank": Ref("eol"),
        "param": seq(
            SP,
            "in",
            GAP,
            name,
            SP,
            "=",
            SP,
            literal,
            opt(SP, "[", SP, signed, SP, ",", SP, signed, SP, "]"),
            opt(SP, Ref("string"), opt(SP, Ref("string"))),
            opt(SP, "@", name),
            Ref("eol"),
        ),
        "assign": seq(SP, name, SP, "=", SP, expr, Ref("eol")),
        "out_line": seq(SP, "out", GAP, expr, Ref("eol")),
        "expr": seq(Ref("or_expr"), rep(seq(SP, "|>", SP, alt(call, name)), 0, MAX_CHAIN)),
        "or_expr": seq(Ref("and_expr"), rep(seq(GAP, "or", GAP, Ref("and_expr")), 0, MAX_CHAIN)),
        "and_expr": seq(Ref("not_expr"), rep(seq(GAP, "and", GAP, Ref("not_expr")), 0, MAX_CHAIN)),
        "not_expr": alt(seq("not", GAP, Ref("not_expr")), Ref("comparison")),
        "comparison": seq(Ref("sum"), opt(SP, words(("==", "!=", "<=", ">=", "<", ">")), SP, Ref("sum"))),
        "sum": seq(Ref("product"), rep(seq(SP, Chars("+\\-"), SP, Ref("product")), 0, MAX_CHAIN)),
        "product": seq(Ref("unary"), rep(seq(SP, Chars("*/%"), SP, Ref("unary")), 0, MAX_CHAIN)),
        "unary": alt(seq("-", SP, Ref("unary")), Ref("power")),
        "power": seq(Ref("postfix"), opt(SP, "**", SP, Ref("unary"))),
        "postfix": seq(Ref("atom"), rep(seq(".", name), 0, 4)),
        "call": seq(name, SP, "(", SP, opt(Ref("args"), SP), ")"),
        "args": seq(Ref("arg"), rep(seq(SP, ",", SP, Ref("arg"))), opt(SP, ",")),
        "arg": alt(seq(name, SP, "=", SP, expr), expr),
        "atom": alt(
            Ref("number"),
            "true",
            "false",
            Ref("string"),
            call,
            name,
            seq("(", SP, expr, SP, ",", SP, expr, SP, ",", SP, expr, SP, ")"),
            seq("(", SP, expr, SP, ")"),
        ),
        **lexical_rules(),
    }
    return Grammar.of(rules, "program")


def export(fmt: str) -> str:
    """The plain grammar as GBNF (llama.cpp) or Lark (llguidance, vLLM, Outlines)."""
    g = plain_grammar()
    header = "PCG grammar for constrained decoding (pcgc grammar); generated from proc3d/llm/syntax.py"
    if fmt == "gbnf":
        return f"# {header}\n{g.gbnf()}"
    if fmt == "lark":
        return f"// {header}\n{g.lark()}"
    raise ValueError(f"unknown grammar format {fmt!r}")
