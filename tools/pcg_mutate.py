"""A grammar-aware mutator for PCG programs, seeded from the project's own programs.

    valid, errors = load_corpus(ROOT)
    case = Mutator(valid, errors).case(seed=1, index=42)     # the same (seed, index) gives the same case
    case.text, case.name, case.ops                    # the program, its file name, what was done

Byte noise mostly tests the lexer. These mutations keep a program near-valid so that it reaches the
passes and the emitters: number literals become edge values (1e308, 2147483648, 3 ** 2147483648,
exp(1000), 5,000-digit literals), node names, arguments and keywords are swapped, lines are spliced
from other programs, parameters get hostile ranges, the output is wrapped in vertex blow-ups
(join, array, instance), and the text gets line separators the lexer does not count (\\f, \\x85,
\\u2028), CRLF, a BOM, tabs and very long lines. Strings and file names carry a marker,
`pcg_fuzz_injected`, which must never become code in a target (tools/fuzz.py looks for it).

Used by tools/fuzz.py (the long run) and tests/test_fuzz.py (the bounded run in the test suite).
It reads the node table for names; it never compiles anything.
"""

from __future__ import annotations

import pathlib
import random
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from proc3d.ir.schema import In, NodeDef, Opt
from proc3d.ir.table import FUNCTIONS, SUGARS

# A name that must never appear as code in any target's output. Strings and file names carry it;
# no mutation uses it as a PCG name (a definition called that would rightly appear as code).
MARKER = "pcg_fuzz_injected"
MAX_CHARS = 2_000_000  # mutations that would grow a program past this are skipped

# ── tokens ─────────────────────────────────────────────────────────────────────────────────────

# Lossless: the tokens' texts concatenate back to the input. The terminals follow pcg.lark; whatever
# the grammar does not know is one OTHER character, so any text tokenizes.
_TOKEN_RE = re.compile(
    r"""(?P<NUMBER>(\d+\.\d*|\.\d+|\d+)([eE][+-]?\d+)?)
      | (?P<NAME>[A-Za-z_][A-Za-z0-9_]*)
      | (?P<STRING>"([^"\\\n]|\\.)*")
      | (?P<COMMENT>\#[^\n]*)
      | (?P<NL>\r?\n)
      | (?P<WS>[ \t\f]+)
      | (?P<OP>\|>|\*\*|==|!=|<=|>=|[-+*/%<>=()\[\],.@])
      | (?P<OTHER>.)""",
    re.VERBOSE | re.DOTALL,
)


@dataclass(frozen=True)
class Tok:
    kind: str
    text: str


def tokenize(text: str) -> list[Tok]:
    return [Tok(m.lastgroup or "OTHER", m.group()) for m in _TOKEN_RE.finditer(text)]


def untokenize(toks: Sequence[Tok]) -> str:
    return "".join(t.text for t in toks)


# ── vocabulary: edge values, hostile names and strings ─────────────────────────────────────────

EDGE_NUMBERS = (
    "0", "0.0", "1", "2", "3", "0.5", "1e308", "1.7976931348623157e308", "1e-308", "5e-324", "4.9e-324",
    "1e309", "2147483647", "2147483648", "4294967296", "9007199254740993", "1e38", "3.5e38", "3.4028236e38",
    "1e39", "65536", "100000", "1000000", "1e7", "1e9", "0.0001", "360", "1e-45", "1e-400", "00001",
    "1.", ".5", "0e0",
)  # fmt: skip

# Expressions that fold (or evaluate) to something huge, non-finite or undefined.
EDGE_EXPRESSIONS = (
    "-0", "-0.0", "-1", "-1e308", "-2147483649",
    "3 ** 2147483648", "10 ** 400", "2 ** 1024", "2.0 ** 1024", "2 ** 31", "2 ** 63", "2 ** 64", "9 ** 9 ** 9",
    "exp(1000)", "exp(710)", "-exp(1000)", "exp(-1000)", "1e308 * 10", "1e308 + 1e308", "-1e308 - 1e308",
    "1e308 * 10 - 1e308 * 10", "0 / 0", "1 / 0", "0 % 0", "1 % 0", "sin(1e308 * 10)", "cos(1e308)",
    "tan(90)", "tan(1e308)", "int(1e308)", "int(1e308 * 10)", "int(-1e308 * 10)",
    'int(1e308 * 10, mode="round")', 'int(0 / 0, mode="floor")', "sqrt(-1)", "log(0)", "log(-1)", "log(0, 0)",
    "log(2, 1)", "acos(2)", "asin(-2)", "(-8) ** 0.5", "(-8) ** (1 / 3)", "0 ** -1", "0.0 ** -1", "1e308 ** 2",
    "10 ** -400", "floor(1e308 * 10)", "ceil(-1e308 * 10)", "round(1e308)", "round(1e308 * 10)", "trunc(1e308 * 10)",
    "degrees(1e308)", "radians(1e308 * 10)", "map_range(1, 0, 0, 0, 1)", "clamp(1e308 * 10, 0, 1)",
    "atan2(0, 0)", "sign(0 / 0)", "fract(1e308)", "fract(1e308 * 10)", "abs(-1e308 * 10)", "min(1e308 * 10, 0 / 0)",
    "lerp(0, 1e308, 1e308)", "1" + "0" * 5000, "9" * 4301, "0." + "0" * 5000 + "1", "1e" + "9" * 30,
    "." + "9" * 400, "1e-" + "9" * 30, "int(2 ** 1024)", "2147483647 + 1", "-2147483648 - 1",
    "2147483647 * 2147483647", "4611686018427387904 * 4", "switch(true, 1e308 * 10, 0)",
)  # fmt: skip

# Expressions in a parameter: derived values that leave a node's range, overflow, or go non-finite
# only once the parameter is bound.
PARAM_EXPRESSIONS = (
    "{p} ** 400", "{p} * 1e308", "{p} * 1e308 * 10", "{p} - 10", "{p} - 1000", "-{p}", "exp({p} * 1000)",
    "int({p} * 1e308)", "int({p} * 1e308 * 10)", "{p} / 0", "1 / ({p} - {p})", "{p} * 2147483648",
    "{p} * 1000000", "{p} ** {p} ** {p}", "sin({p} * 1e308 * 10)", "log({p} - {p})", "sqrt(-{p})",
    "{p} % 0", "10 ** {p}", "{p} * 0", "({p}, {p}, {p})",
)  # fmt: skip

RANGES = (
    "[-1e308, 1e308]", "[1e308, 1.7976931348623157e308]", "[-1.7976931348623157e308, -1e308]", "[0, 1]",
    "[0.0, 1.0]", "[1, 0]", "[5, 5]", "[-2147483649, 2147483648]", "[0, 1e309]", "[0, 10 ** 400]",
    "[0, 3 ** 2147483648]", "[-1, 1e-308]", "[0, 1" + "0" * 400 + "]", "[-1e308 * 10, 1e308 * 10]",
    "[0 / 0, 1]", "[exp(1000), exp(1001)]", "[1e-308, 2e-308]", "[0, 4096]", "[0, 2147483647]",
    "[-2147483648, 0]", "[3, 10]", "[-10, -3]", "[0.5, 1.5]", '["a", "b"]', "[true, false]", "[(0, 0, 0), 1]",
)  # fmt: skip

# Names that mean something in some target language (Python, OpenSCAD, USD, Infinigen), that clash
# after a target's renaming (x, x_1), or that are keywords of PCG itself.
HOSTILE_NAMES = (
    "x", "x_1", "x_2", "a_1", "cube_1", "join_1", "def", "class", "import", "lambda", "None", "True", "self",
    "bpy", "nw", "np", "math", "os", "sys", "__import__", "exec", "eval", "print", "module", "function",
    "let", "each", "for", "if", "else", "PI", "over", "prim", "Xform", "Mesh", "group", "node", "_", "__",
    "_0", "in_", "out_", "cube", "join", "T", "S", "R", "switch", "true_", "n1", "pcg_fuzz",
    "a" * 300, "B" * 70, "é", "in", "out", "true", "false", "and", "or", "not",
)  # fmt: skip

# String payloads (written as PCG string literals: only \" \\ \n \t escapes are valid).
HOSTILE_STRINGS = (
    r'"\n' + MARKER + r'()\n"',
    r'"\"; ' + MARKER + r'(); \""',
    r'"\"\"\"\n' + MARKER + r'()\n\"\"\""',
    "\"'''\\n" + MARKER + "()\\n'''\"",
    r'"}\n def Xform \"' + MARKER + r'\" {\n"',
    r'"*/ ' + MARKER + r'(); /*"',
    r'"\\"',
    r'"\\\n' + MARKER + r'()"',
    r'"\t\t"',
    '"é☃ 日本語 \U0001f600"',
    '"\u2028' + MARKER + '()"',
    '"\x85' + MARKER + '"',
    '"' + "w" * 5000 + '"',
    '""',
    '" "',
    '"%s%d{0}${x}"',
    '"<script>"',
    '"ngon"', '"triangles"', '"none"', '"round"', '"floor"', '"ceiling"', '"truncate"', '"x"', '"y"', '"z"',
    '"union"', '"intersect"', '"difference"', '"NGON"', '"Ngon"',
)  # fmt: skip

# File names the case is compiled under: they reach headers, group names and prim names.
HOSTILE_FILENAMES = (
    "a\n" + MARKER + "()\n.pcg",
    "a\n" + MARKER + "()\n#.pcg",
    'x"; ' + MARKER + '(); ".pcg',
    "x'; " + MARKER + "(); '.pcg",
    "*/" + MARKER + "();/*.pcg",
    '"""\n' + MARKER + '()\n""".pcg',
    "}\ndef Xform " + MARKER + " {\n.pcg",
    "name with spaces.pcg",
    "é☃.pcg",
    "\u2028" + MARKER + ".pcg",
    ".pcg",
    "-.pcg",
    "0.pcg",
    "def.pcg",
    "a/b/c.pcg",
    "../up.pcg",
    "back\\slash.pcg",
    "{}%s$x.pcg",
    "\t.pcg",
    "x" * 300 + ".pcg",
    "nul\x00byte.pcg",
)  # fmt: skip

SEPARATORS = (
    "\f", "\x85", "\u2028", "\u2029", "\v", "\x1c", "\x1d", "\x1e", "\r", "\x00", "\t", "\xa0", "\ufeff", "\u200b", "é",
)  # fmt: skip

BIG_COUNTS = ("0", "-1", "2", "1000", "4096", "100000", "10000000", "2147483648", "1e9", "3 ** 2147483648")

# Heavy but valid geometry: each is under the default vertex limit alone; joined or instanced they
# are not (issue 13: twelve grids that each fit reach 7.8 GB once joined).
HEAVY_SHAPES = (
    "grid(1, 1, 3000, 3000)",
    "grid(1, 1, 1000, 1000)",
    "uv_sphere(segments=1024, rings=1024)",
    "cylinder(vertices=4096, side_segments=512, fill_segments=512)",
    "cube(vertices_x=1000, vertices_y=1000, vertices_z=1000)",
    "ico_sphere(subdivisions=10)",
    "torus(1, 0.2, 4096, 4096)",
    "line(10000000, (0, 0, 0), (1, 0, 0))",
    "curve_circle(1, 1000000) |> curve_to_mesh(curve_circle(0.1, 1000))",
)


def node_names() -> list[str]:
    """Every PCG function name: the node table's, plus the sugars (T, R, S)."""
    return sorted({*FUNCTIONS, *SUGARS})


def _inputs_of(name: str) -> list[In]:
    if name in SUGARS:
        return list(SUGARS[name].inputs)
    return [i for n in FUNCTIONS.get(name, ()) for i in n.inputs]


def _options_of(name: str) -> list[Opt]:
    nodes: Sequence[NodeDef] = FUNCTIONS.get(name, ())
    return [o for n in nodes for o in n.options]


def _all_keywords() -> list[str]:
    names = {i.name for n in FUNCTIONS.values() for d in n for i in d.inputs}
    names |= {o.name for n in FUNCTIONS.values() for d in n for o in d.options}
    return sorted(names)


def _all_choices() -> list[str]:
    out: set[str] = set()
    for nodes in FUNCTIONS.values():
        for d in nodes:
            for o in d.options:
                out |= {f'"{c}"' if isinstance(c, str) else str(c).lower() for c in o.choices}
    return sorted(out)


NODE_NAMES = node_names()
KEYWORD_NAMES = _all_keywords()
OPTION_CHOICES = _all_choices()

# ── the corpus ─────────────────────────────────────────────────────────────────────────────────


def load_corpus(root: pathlib.Path) -> tuple[list[str], list[str]]:
    """The seed programs: (the examples and golden programs, the golden error cases)."""
    valid = [*sorted((root / "examples").glob("*.pcg")), *sorted((root / "tests" / "golden").glob("*.pcg"))]
    errors = sorted((root / "tests" / "golden" / "errors").glob("*.pcg"))
    return [p.read_text(encoding="utf-8") for p in valid], [p.read_text(encoding="utf-8") for p in errors]


# ── mutations ──────────────────────────────────────────────────────────────────────────────────


@dataclass
class Context:
    """What a mutation may read besides the text: the corpus (for splicing) and the RNG."""

    corpus: Sequence[str]
    rng: random.Random
    corpus_lines: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.corpus_lines:
            self.corpus_lines = [ln for t in self.corpus for ln in t.splitlines() if ln.strip()]


Mutation = Callable[[str, Context], "str | None"]  # None: the mutation does not apply to this text


def _indices(toks: Sequence[Tok], kind: str) -> list[int]:
    return [i for i, t in enumerate(toks) if t.kind == kind]


def _replace_tok(toks: list[Tok], i: int, text: str) -> str:
    return untokenize([*toks[:i], Tok("X", text), *toks[i + 1 :]])


def _params(text: str) -> list[str]:
    return re.findall(r"^\s*in\s+([A-Za-z_]\w*)", text, re.MULTILINE)


def _defined(text: str) -> list[str]:
    return re.findall(r"^\s*(?:in\s+)?([A-Za-z_]\w*)\s*=", text, re.MULTILINE)


def m_edge_number(text: str, cx: Context) -> str | None:
    """A number literal becomes an edge value."""
    toks = tokenize(text)
    nums = _indices(toks, "NUMBER")
    if not nums:
        return None
    return _replace_tok(toks, cx.rng.choice(nums), cx.rng.choice(EDGE_NUMBERS))


def m_edge_expression(text: str, cx: Context) -> str | None:
    """A number literal becomes an expression that overflows, goes non-finite or is undefined."""
    toks = tokenize(text)
    nums = _indices(toks, "NUMBER")
    if not nums:
        return None
    expr = cx.rng.choice(EDGE_EXPRESSIONS)
    return _replace_tok(toks, cx.rng.choice(nums), f"({expr})" if cx.rng.random() < 0.5 else expr)


def m_param_expression(text: str, cx: Context) -> str | None:
    """A number literal becomes an expression of a parameter (derived values out of range)."""
    toks = tokenize(text)
    on_param = _param_lines(toks)
    nums = [i for i in _indices(toks, "NUMBER") if not on_param[i]]
    params = _params(text)
    if not nums or not params:
        return None
    expr = cx.rng.choice(PARAM_EXPRESSIONS).format(p=cx.rng.choice(params))
    return _replace_tok(toks, cx.rng.choice(nums), f"({expr})")


def _param_lines(toks: Sequence[Tok]) -> list[bool]:
    """For each token: is it on a line that declares a parameter (`in name = …`)?"""
    out: list[bool] = []
    state: bool | None = None  # None: nothing but blanks seen on this line yet
    for t in toks:
        if t.kind == "NL":
            state = None
        elif state is None and t.kind != "WS":
            state = t.kind == "NAME" and t.text == "in"
        out.append(bool(state))
    return out


def calls(toks: Sequence[Tok]) -> list[tuple[int, int, int]]:
    """(name index, '(' index, matching ')' index) of every call; unbalanced calls are left out."""
    out: list[tuple[int, int, int]] = []
    stack: list[int] = []
    match: dict[int, int] = {}
    for i, t in enumerate(toks):
        if t.text in ("(", "["):
            stack.append(i)
        elif t.text in (")", "]") and stack:
            match[stack.pop()] = i
    for i, t in enumerate(toks):
        if t.kind != "NAME":
            continue
        j = i + 1
        while j < len(toks) and toks[j].kind == "WS":
            j += 1
        if j < len(toks) and toks[j].text == "(" and j in match:
            out.append((i, j, match[j]))
    return out


def split_args(toks: Sequence[Tok], lo: int, hi: int) -> list[list[Tok]]:
    """The top-level arguments of toks[lo+1:hi] (the tokens between a call's parentheses)."""
    args: list[list[Tok]] = [[]]
    depth = 0
    for t in toks[lo + 1 : hi]:
        if t.text in ("(", "["):
            depth += 1
        elif t.text in (")", "]"):
            depth -= 1
        if t.text == "," and depth == 0:
            args.append([])
        else:
            args[-1].append(t)
    return [a for a in args if untokenize(a).strip()]


def m_swap_node(text: str, cx: Context) -> str | None:
    """A call's node name becomes another node's (or a misspelling of one)."""
    toks = tokenize(text)
    found = calls(toks)
    pipes = [i + 1 for i, t in enumerate(toks[:-1]) if t.text == "|>"]
    targets = [c[0] for c in found] + [p + (toks[p].kind == "WS") for p in pipes if p < len(toks)]
    targets = [i for i in targets if i < len(toks) and toks[i].kind == "NAME"]
    if not targets:
        return None
    name = cx.rng.choice(NODE_NAMES)
    if cx.rng.random() < 0.2:
        name = _misspell(name, cx.rng)
    return _replace_tok(toks, cx.rng.choice(targets), name)


def _misspell(name: str, rng: random.Random) -> str:
    if len(name) < 2:
        return name + "x"
    i = rng.randrange(len(name) - 1)
    how = rng.randrange(3)
    if how == 0:
        return name[:i] + name[i + 1 :]
    if how == 1:
        return name[:i] + name[i + 1] + name[i] + name[i + 2 :]
    return name[:i] + rng.choice("aeiouxz") + name[i:]


def m_arguments(text: str, cx: Context) -> str | None:
    """Drop, duplicate or swap a call's arguments, or rename, add or strip a keyword."""
    toks = tokenize(text)
    found = calls(toks)
    if not found:
        return None
    name_i, lo, hi = cx.rng.choice(found)
    node = toks[name_i].text
    args = [untokenize(a).strip() for a in split_args(toks, lo, hi)]
    how = cx.rng.randrange(8)
    kw_names = [i.name for i in _inputs_of(node)] + [o.name for o in _options_of(node)] or KEYWORD_NAMES
    if how == 0 and args:
        del args[cx.rng.randrange(len(args))]
    elif how == 1 and args:
        i = cx.rng.randrange(len(args))
        args.insert(i, args[i])
    elif how == 2 and len(args) > 1:
        i, j = cx.rng.sample(range(len(args)), 2)
        args[i], args[j] = args[j], args[i]
    elif how == 3 and args:
        i = cx.rng.randrange(len(args))
        value = args[i].split("=", 1)[1].strip() if _is_kwarg(args[i]) else args[i]
        args[i] = f"{cx.rng.choice(kw_names if cx.rng.random() < 0.7 else KEYWORD_NAMES)}={value}"
    elif how == 4 and args:
        i = cx.rng.randrange(len(args))
        if _is_kwarg(args[i]):
            args[i] = args[i].split("=", 1)[1].strip()
    elif how == 5:
        value = cx.rng.choice((*EDGE_NUMBERS, *BIG_COUNTS, *OPTION_CHOICES, "(1, 2, 3)", "cube()", "true"))
        args.insert(cx.rng.randrange(len(args) + 1), f"{cx.rng.choice(kw_names)}={value}")
    elif how == 6:
        args = args * cx.rng.choice((2, 10, 100))
    else:
        opts = _options_of(node)
        if not opts:
            return None
        o = cx.rng.choice(opts)
        choice = cx.rng.choice((*OPTION_CHOICES, *HOSTILE_STRINGS[:8], "1", "true", "x"))
        args.append(f"{o.name}={choice}")
    return untokenize(toks[: lo + 1]) + ", ".join(args) + untokenize(toks[hi:])


def _is_kwarg(arg: str) -> bool:
    return re.match(r"^[A-Za-z_]\w*\s*=(?!=)", arg) is not None


def m_splice_line(text: str, cx: Context) -> str | None:
    """Insert a line from another program of the corpus."""
    lines = text.split("\n")
    lines.insert(cx.rng.randrange(len(lines) + 1), cx.rng.choice(cx.corpus_lines))
    return "\n".join(lines)


def m_lines(text: str, cx: Context) -> str | None:
    """Duplicate, delete or swap lines."""
    lines = text.split("\n")
    if len(lines) < 2:
        return None
    i, j = cx.rng.randrange(len(lines)), cx.rng.randrange(len(lines))
    how = cx.rng.randrange(3)
    if how == 0:
        lines.insert(j, lines[i])
    elif how == 1:
        del lines[i]
    else:
        lines[i], lines[j] = lines[j], lines[i]
    return "\n".join(lines)


def m_rename(text: str, cx: Context) -> str | None:
    """Rename a definition: at its definition only, or everywhere (onto another name or a hostile one)."""
    names = _defined(text)
    if not names:
        return None
    old = cx.rng.choice(names)
    new = cx.rng.choice((*HOSTILE_NAMES, *names))
    toks = tokenize(text)
    hits = [i for i, t in enumerate(toks) if t.kind == "NAME" and t.text == old]
    if cx.rng.random() < 0.3:
        hits = hits[:1]
    out = list(toks)
    for i in hits:
        out[i] = Tok("NAME", new)
    return untokenize(out)


def m_nesting(text: str, cx: Context) -> str | None:
    """Deep nesting: parentheses, unary minus, `not`, nested calls or a long pipe chain."""
    toks = tokenize(text)
    nums = _indices(toks, "NUMBER")
    depth = cx.rng.choice((10, 50, 100, 300, 1000, 3000, 10000))
    how = cx.rng.randrange(5)
    if how < 3:
        if not nums:
            return None
        i = cx.rng.choice(nums)
        x = toks[i].text
        wrapped = ("(" * depth + x + ")" * depth, "-" * depth + x, "(" + "- (" * depth + x + ")" * (depth + 1))[how]
        return _replace_tok(toks, i, wrapped)
    out = _out_expr(text)
    if out is None:
        return None
    head, expr = out
    if how == 3:
        return head + "T(" * depth + expr + ", 0, 0, 0)" * depth + "\n"
    return head + expr + " |> T(0, 0, 0)" * depth + "\n"


def _out_expr(text: str) -> tuple[str, str] | None:
    """(everything before the last `out` line, that line's expression)."""
    m = list(re.finditer(r"^out[ \t]+(.*)$", text, re.MULTILINE))
    if not m:
        return None
    last = m[-1]
    return text[: last.start()] + text[last.end() :].lstrip("\n") + "out ", last.group(1).strip()


def m_param(text: str, cx: Context) -> str | None:
    """A parameter's default or range becomes an edge case: huge, inverted, int vs float, non-finite."""
    lines = text.split("\n")
    rows = [i for i, ln in enumerate(lines) if re.match(r"\s*in\s", ln)]
    if not rows:
        name = cx.rng.choice(("p", "n", "self"))
        return f"in {name} = {cx.rng.choice(EDGE_NUMBERS)} {cx.rng.choice(RANGES)}\n" + text
    i = cx.rng.choice(rows)
    m = re.match(r"(\s*in\s+[A-Za-z_]\w*\s*=\s*)([^\[\"@#]*?)(\s*\[[^\]]*\])?(.*)$", lines[i])
    if not m:
        return None
    head, default, rng_text, rest = m.group(1), m.group(2), m.group(3) or "", m.group(4)
    how = cx.rng.randrange(4)
    if how == 0:
        default = cx.rng.choice((*EDGE_NUMBERS, *EDGE_EXPRESSIONS[:20], "true", '"s"', "(1e308, 0, 0)"))
    elif how == 1:
        rng_text = " " + cx.rng.choice(RANGES)
    elif how == 2:
        rng_text = ""
    else:  # int literal <-> float literal
        default = default[:-2] if default.endswith(".0") else (default + ".0" if default.isdigit() else default)
    lines[i] = f"{head}{default}{rng_text}{rest}"
    return "\n".join(lines)


def m_blowup(text: str, cx: Context) -> str | None:
    """Wrap the output in something that multiplies its vertices (join, mirror, array, instance)."""
    out = _out_expr(text)
    if out is None:
        return None
    head, e = out
    heavy = cx.rng.choice(HEAVY_SHAPES)
    count = cx.rng.choice(BIG_COUNTS)
    k = cx.rng.choice((2, 3, 12, 50))
    wrapped = cx.rng.choice(
        (
            f"join({', '.join([e] * k)})",
            f"array({e}, {count}, (1, 0, 0))",
            f'mirror(mirror(mirror({e}, axis="y"), axis="z"))',
            f"instance(grid(1, 1, {cx.rng.choice(('10', '300', '3000'))}, 300), {e}) |> realize",
            f"realize(instance({heavy}, {e}))",
            f"join({', '.join([heavy] * k)})",
            f"join({e}, {heavy})",
            f"difference({e}, {heavy})",
            f"union({e}, {e} |> T(0.1, 0, 0))",
            f"array(array({e}, {count}, (1, 0, 0)), {count}, (0, 1, 0))",
            f"{heavy} |> extrude(1)",
            f"mirror(join({heavy}, {heavy}))",
        )
    )
    return head + wrapped + "\n"


def m_separator(text: str, cx: Context) -> str | None:
    """Insert a character that some line counters see as a line break and the lexer does not."""
    sep = cx.rng.choice(SEPARATORS)
    where = cx.rng.randrange(3)
    if where == 0:  # at the end of a line (inside a comment when there is one)
        ends = [m.start() for m in re.finditer("\n", text)] or [len(text)]
        i = cx.rng.choice(ends)
    elif where == 1:  # in a comment
        comments = [m.end() for m in re.finditer(r"#[^\n]*", text)] or [0]
        i = cx.rng.choice(comments)
    else:
        i = cx.rng.randrange(len(text) + 1)
    return text[:i] + sep + text[i:]


def m_layout(text: str, cx: Context) -> str | None:
    """CRLF or CR line ends, a BOM, tabs, no final newline, backslash continuations."""
    how = cx.rng.randrange(7)
    if how == 0:
        return text.replace("\n", "\r\n")
    if how == 1:
        return "\ufeff" + text
    if how == 2:
        return text.replace("    ", "\t").replace(" = ", "\t=\t")
    if how == 3:
        return text.rstrip("\n")
    if how == 4:
        return text.replace("\n", "\r")
    if how == 5:
        return text.replace(", ", ", \\\n")
    return text.replace("(", "(\n").replace(",", ",\n\n")


def m_long_line(text: str, cx: Context) -> str | None:
    """A very long line: a long sum, comment, name, string or literal."""
    n = cx.rng.choice((1_000, 10_000, 100_000, 400_000))
    line = cx.rng.choice(
        (
            "x = " + " + ".join(["1"] * (n // 4)),
            "#" + "c" * n,
            "n" * n + " = 1",
            'in p = 1 "' + "l" * n + '"',
            "x = " + "9" * n,
            "out join(" + ", ".join(["cube()"] * (n // 8)) + ")",
            "x = (" + ", ".join(["1"] * 3) + ")" + " + (1, 1, 1)" * (n // 12),
        )
    )
    lines = text.split("\n")
    lines.insert(cx.rng.randrange(len(lines) + 1), line)
    return "\n".join(lines)


def m_many_errors(text: str, cx: Context) -> str | None:
    """Many diagnostics at once: unused definitions, misspelt names, unknown nodes (quadratic did-you-mean)."""
    n = cx.rng.choice((100, 1000, 3000, 20000))
    row = cx.rng.choice(
        (
            "unused_{i} = {i}",
            "m_{i} = cubee(size=1)",
            "q_{i} = undefined_name_{i} + 1",
            "k_{i} = cube(sizee={i})",
            "in p_{i} = 1 [0, 2]",
            "out cube()",
            "x = 1",
        )
    )
    block = "\n".join(row.format(i=i) for i in range(n))
    return block + "\n" + text if cx.rng.random() < 0.5 else text + "\n" + block + "\n"


def m_string(text: str, cx: Context) -> str | None:
    """A string literal (label, option) becomes a hostile payload, or a label is added to a parameter."""
    toks = tokenize(text)
    strs = _indices(toks, "STRING")
    payload = cx.rng.choice(HOSTILE_STRINGS)
    if strs and cx.rng.random() < 0.7:
        return _replace_tok(toks, cx.rng.choice(strs), payload)
    lines = text.split("\n")
    rows = [i for i, ln in enumerate(lines) if re.match(r"\s*in\s", ln) and "#" not in ln]
    if not rows:
        return None
    i = cx.rng.choice(rows)
    lines[i] = re.sub(r'\s*"([^"\\]|\\.)*"', "", lines[i]).split("@")[0].rstrip() + f" {payload} {payload}"
    return "\n".join(lines)


def m_token(text: str, cx: Context) -> str | None:
    """Token noise: delete, duplicate or replace one token, or swap an operator."""
    toks = tokenize(text)
    real = [i for i, t in enumerate(toks) if t.kind not in ("WS",)]
    if not real:
        return None
    i = cx.rng.choice(real)
    how = cx.rng.randrange(4)
    if how == 0:
        return untokenize(toks[:i] + toks[i + 1 :])
    if how == 1:
        return untokenize(toks[: i + 1] + toks[i:])
    if how == 2:
        ops = ["+", "-", "*", "/", "%", "**", "<", ">", "==", "!=", "and", "or", "not", "|>", ".", ",", "=", "@"]
        return _replace_tok(toks, i, cx.rng.choice(ops))
    pool = [t.text for t in tokenize(cx.rng.choice(cx.corpus)) if t.kind not in ("WS", "COMMENT")]
    return _replace_tok(toks, i, cx.rng.choice(pool)) if pool else None


def m_vector(text: str, cx: Context) -> str | None:
    """A number becomes a vector or a geometry; a vector becomes a number (type confusion)."""
    toks = tokenize(text)
    nums = _indices(toks, "NUMBER")
    if not nums:
        return None
    value = cx.rng.choice(
        ("(1, 2, 3)", "(1e308, 1e308, 1e308)", "(0 / 0, 0, 0)", "cube()", "true", '"s"', "(1, (2, 3, 4), 5)")
    )
    return _replace_tok(toks, cx.rng.choice(nums), value)


def m_attr(text: str, cx: Context) -> str | None:
    """Attribute access on anything: `.x` on geometry, `.w`, chained `.x.x`."""
    toks = tokenize(text)
    names = [i for i in _indices(toks, "NAME") if toks[i].text not in ("in", "out", "true", "false")]
    if not names:
        return None
    i = cx.rng.choice(names)
    return _replace_tok(toks, i, toks[i].text + cx.rng.choice((".x", ".y", ".w", ".x.x", ".size", ".self")))


MUTATIONS: dict[str, Mutation] = {
    "edge_number": m_edge_number,
    "edge_expression": m_edge_expression,
    "param_expression": m_param_expression,
    "swap_node": m_swap_node,
    "arguments": m_arguments,
    "splice_line": m_splice_line,
    "lines": m_lines,
    "rename": m_rename,
    "nesting": m_nesting,
    "param": m_param,
    "blowup": m_blowup,
    "separator": m_separator,
    "layout": m_layout,
    "long_line": m_long_line,
    "many_errors": m_many_errors,
    "string": m_string,
    "token": m_token,
    "vector": m_vector,
    "attr": m_attr,
}

# How often each mutation is drawn: near-valid ones often; the expensive ones (huge texts, vertex
# blow-ups, thousands of errors) rarely, so that a run covers many programs.
EXPENSIVE = ("blowup", "long_line", "many_errors")
WEIGHTS: dict[str, float] = {
    "edge_number": 10,
    "edge_expression": 10,
    "param_expression": 8,
    "swap_node": 6,
    "arguments": 10,
    "splice_line": 5,
    "lines": 5,
    "rename": 5,
    "nesting": 2,
    "param": 8,
    "blowup": 3,
    "separator": 4,
    "layout": 3,
    "long_line": 0.5,
    "many_errors": 0.5,
    "string": 4,
    "token": 5,
    "vector": 3,
    "attr": 2,
}


@dataclass(frozen=True)
class Case:
    text: str
    name: str
    ops: tuple[str, ...]
    seed_index: int  # which corpus program it started from (valid seeds first, then error seeds)


def apply(text: str, ops: Sequence[str], cx: Context) -> tuple[str, tuple[str, ...]]:
    """Apply the named mutations in order; the ones that do not apply (or would overgrow) are skipped."""
    done: list[str] = []
    for op in ops:
        out = MUTATIONS[op](text, cx)
        if out is not None and out != text and len(out) <= MAX_CHARS:
            text = out
            done.append(op)
    return text, tuple(done)


class Mutator:
    """Draws cases from seed programs; `error_seeds` (programs that fail on purpose) are drawn less."""

    ERROR_SEED_SHARE = 0.15

    def __init__(
        self, corpus: Sequence[str], error_seeds: Sequence[str] = (), weights: Mapping[str, float] | None = None
    ) -> None:
        if not corpus:
            raise ValueError("the mutator needs at least one seed program")
        self.valid = len(corpus)
        self.corpus = [*corpus, *error_seeds]
        self._lines = [ln for t in self.corpus for ln in t.splitlines() if ln.strip()]
        chosen = {**WEIGHTS, **(weights or {})}
        self._names = [n for n in MUTATIONS if chosen[n] > 0]
        self._weights = [chosen[n] for n in self._names]

    def case(self, seed: int, index: int) -> Case:
        """Case `index` of run `seed`: independent of every other case, so runs shard and resume."""
        rng = random.Random(f"pcg-fuzz:{seed}:{index}")
        errors = len(self.corpus) - self.valid
        if errors and rng.random() < self.ERROR_SEED_SHARE:
            start = self.valid + rng.randrange(errors)
        else:
            start = rng.randrange(self.valid)
        k = 1
        while k < 6 and rng.random() < 0.5:
            k += 1
        ops = rng.choices(self._names, self._weights, k=k)
        cx = Context(self.corpus, rng, self._lines)
        text, done = apply(self.corpus[start], ops, cx)
        name = rng.choice(HOSTILE_FILENAMES) if rng.random() < 0.05 else "fuzz.pcg"
        return Case(text, name, done, start)
