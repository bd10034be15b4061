"""Scoped, typed grammars for one line of PCG: the heart of constrained generation.

The generator asks for a program one line at a time. For each line it builds a grammar from the
names defined so far (`Scope`) and the call signatures derived from the node table
(`signatures.py`): a name may only be used after its definition and only where its type fits, a
geometry slot takes geometry of a kind the node works on, a count takes an int, a node takes only its
own keyword arguments (each at most once, in table order) and an option only its choices. A new name
is never a keyword, a function or a name already defined. So every line the grammar admits passes
the type checker; what it cannot see (a constant outside a node's range, a default outside its
slider) the generator checks with the compiler, asking again with `strict=True`, where ranged slots
take only in-range literals or names of non-constant values, and parameters have no range.

The text is the canonical form `pcgc fmt` writes (single spaces, `name=value` keywords), which is also
what the examples in the prompt look like.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

from proc3d.ir import table
from proc3d.ir.core import format_option
from proc3d.ir.types import GeometryType, Type
from proc3d.lang.parser import KEYWORDS
from proc3d.llm.cfg import NEVER, Chars, Expr, Grammar, Lit, Ref, alt, excluding, opt, rep, seq, words
from proc3d.llm.signatures import (
    GEOMETRY_CLASSES,
    NONE,
    Signature,
    Slot,
    classes_of,
    signatures,
    variadic_functions,
)

MAX_NEW_NAME = 24
MAX_OPERANDS = 6  # in one arithmetic chain or join
MAX_DEPTH = 2  # calls nested in calls
MAX_LABEL = 40
RANGED_INTS = 256  # literals offered in a ranged int slot: min .. min + 255 (within max)
RESERVED = frozenset(KEYWORDS) | frozenset(table.FUNCTIONS) | frozenset(table.SUGARS)


@dataclass(frozen=True)
class Scope:
    """What is defined above the line: each name's type, and which values are not constants."""

    types: Mapping[str, Type] = field(default_factory=dict)
    dynamic: frozenset[str] = frozenset()  # depends on a parameter, so no range check folds it
    taken: frozenset[str] = frozenset()  # every name defined (some may lack a type: see scope_of)

    def names(self, cls: str, dynamic_only: bool = False) -> list[str]:
        return sorted(
            n for n, t in self.types.items() if cls in _classes(t) and (not dynamic_only or n in self.dynamic)
        )

    @property
    def has_geometry(self) -> bool:
        return any(isinstance(t, GeometryType) for t in self.types.values())


def _classes(t: Type) -> frozenset[str]:
    c = classes_of(t)
    return c | {"vf"} if c & {"v", "f"} else c


_COVERS = {"geo": set(GEOMETRY_CLASSES), "f": {"f", "i"}, "vf": {"vf", "v", "f", "i"}}


def _covers(a: str, b: str) -> bool:
    return a == b or b in _COVERS.get(a, set())


def _keep_widest(sigs: Iterable[Signature]) -> list[Signature]:
    # A signature whose every slot is covered by another's (that still gives the class) adds nothing.
    sigs = list(sigs)
    out = []
    for s in sigs:
        dominated = any(
            o is not s
            and o.function == s.function
            and all(_covers(a.cls, b.cls) for a, b in zip(o.slots, s.slots, strict=True))
            and [a.cls for a in o.slots] != [b.cls for b in s.slots]
            for o in sigs
        )
        if not dominated:
            out.append(s)
    return out


class _Builder:
    def __init__(self, scope: Scope, strict: bool) -> None:
        self.scope, self.strict = scope, strict
        self.rules: dict[str, Expr] = {}

    def rule(self, name: str, body: Expr) -> Ref:
        self.rules.setdefault(name, body)
        return Ref(name)

    # ── leaves ───────────────────────────────────────────────────────────────────────────────

    def number(self) -> Ref:
        d = rep(Chars("0-9"), 1, 4)
        return self.rule("num", seq(d, opt(".", d)))

    def names(self, cls: str, dynamic_only: bool = False) -> list[Expr]:
        return [Ref(self.rule(f"name-{n}", seq(n)).name) for n in self.scope.names(cls, dynamic_only)]

    # ── expressions, one nonterminal per class and nesting depth ─────────────────────────────
    # Nesting is bounded (MAX_DEPTH calls deep; the innermost arguments are names, literals and
    # arithmetic on them): every open alternative is a parse stack that llama.cpp checks against the
    # whole vocabulary at every token, and unbounded nesting multiplies them past usable speed.

    def expr(self, cls: str, d: int = 0) -> Ref:
        name = f"e-{cls}-{d}"
        if name in self.rules:
            return Ref(name)
        self.rules[name] = Chars("\\x00")  # placeholder while recursing
        if cls in GEOMETRY_CLASSES:
            body = self.geometry(cls, d)
        elif cls == "f":
            body = self.chain(seq(opt("-"), self.f_atom(d)), ("+", "-", "*", "/"))
        elif cls == "i":
            closed = [op for op, fn in _arith().items() if table.NODES[f"math.{fn}"].int_closed and op != "**"]
            body = self.chain(seq(opt("-"), self.i_atom(d)), tuple(closed))
        elif cls == "b":
            term = self.rule(f"b-term-{d}", alt(seq("not ", Ref(f"b-term-{d}")), self.b_atom(d)))
            body = seq(term, rep(seq(alt(" and ", " or "), term), 0, MAX_OPERANDS - 1))
        elif cls == "v":
            body = self.chain(seq(self.v_atom(d), opt(" * ", self.f_atom(d))), ("+", "-"))
        else:  # vf
            body = alt(self.expr("v", d), self.expr("f", d))
        self.rules[name] = body
        return Ref(name)

    def chain(self, term: Expr, ops: tuple[str, ...]) -> Expr:
        return seq(term, rep(seq(" ", words(ops), " ", term), 0, MAX_OPERANDS - 1))

    def calls(self, cls: str, d: int) -> list[Expr]:
        if d >= MAX_DEPTH:
            return []
        return [self.call(s, d) for s in _keep_widest(s for s in signatures() if cls in s.result)]

    def nested(self, cls: str, d: int) -> list[Expr]:
        return [seq("(", self.expr(cls, d + 1), ")")] if d < MAX_DEPTH else []

    def f_atom(self, d: int) -> Ref:
        key = f"f-atom-{d}"
        if key not in self.rules:
            self.rules[key] = Chars("\\x00")
            comps = [seq(n, ".", Chars("xyz")) for n in self.names("v")]
            self.rules[key] = alt(self.number(), *self.names("f"), *comps, *self.calls("f", d), *self.nested("f", d))
        return Ref(key)

    def i_atom(self, d: int) -> Ref:
        key = f"i-atom-{d}"
        if key not in self.rules:
            self.rules[key] = Chars("\\x00")
            self.rules[key] = alt(rep(Chars("0-9"), 1, 4), *self.names("i"), *self.calls("i", d), *self.nested("i", d))
        return Ref(key)

    def b_atom(self, d: int) -> Ref:
        key = f"b-atom-{d}"
        if key not in self.rules:
            self.rules[key] = Chars("\\x00")
            f = self.expr("f", min(d + 1, MAX_DEPTH))
            compare = seq(f, " ", words(("==", "!=", "<=", ">=", "<", ">")), " ", f)
            self.rules[key] = alt("true", "false", *self.names("b"), *self.calls("b", d), compare, *self.nested("b", d))
        return Ref(key)

    def v_atom(self, d: int) -> Ref:
        key = f"v-atom-{d}"
        if key not in self.rules:
            self.rules[key] = Chars("\\x00")
            f = self.expr("f", min(d + 1, MAX_DEPTH))
            literal = seq("(", f, ", ", f, ", ", f, ")")
            self.rules[key] = alt(literal, *self.names("v"), *self.calls("v", d), *self.nested("v", d))
        return Ref(key)

    def geometry(self, cls: str, d: int) -> Expr:
        # An atom of some class S, then pipe steps: `a |> f(args)` is f(a, args), so a step takes the
        # class so far as its first argument and gives its own; the chain must end in `cls`. Atoms are
        # split by their most specific class, so one call is not offered twice (as mesh and as geo).
        return alt(*(seq(self.g_atom(s, d), self.tail(s, cls, d)) for s in GEOMETRY_CLASSES))

    def g_atom(self, cls: str, d: int) -> Ref:
        key = f"g-atom-{cls}-{d}"
        if key not in self.rules:
            self.rules[key] = Chars("\\x00")
            names = [
                Ref(self.rule(f"name-{n}", seq(n)).name)
                for n in self.scope.names(cls)
                if cls in _most_specific(_classes(self.scope.types[n]))
            ]
            calls = (
                []
                if d >= MAX_DEPTH
                else [self.call(s, d) for s in _keep_widest(s for s in signatures() if cls in _most_specific(s.result))]
            )
            joins = self.joins(cls, d) if d < MAX_DEPTH else []
            self.rules[key] = alt(*names, *calls, *joins)
        return Ref(key)

    def tail(self, have: str, want: str, d: int) -> Ref:
        key = f"tail-{have}-{want}-{d}"
        if key in self.rules:
            return Ref(key)
        self.rules[key] = Chars("\\x00")
        steps: list[Expr] = []
        if d < MAX_DEPTH:
            for s in _pipe_steps(have):
                for nxt in _most_specific(s.result):
                    steps.append(seq(" |> ", self.call(s, d, piped=True), self.tail(nxt, want, d)))
        body = alt(*steps) if steps else None
        if _covers(want, have):
            body = opt(body) if body is not None else seq("")
        self.rules[key] = body if body is not None else self.never()
        return Ref(key)

    def never(self) -> Ref:
        return NEVER

    def joins(self, cls: str, d: int) -> list[Expr]:
        out: list[Expr] = []
        for function, _ in variadic_functions():
            anyg = self.expr("geo", d + 1)
            if cls == "geo":
                out.append(seq(f"{function}(", anyg, rep(seq(", ", anyg), 0, 2 * MAX_OPERANDS - 1), ")"))
            else:  # at least one operand of the class
                before = rep(seq(anyg, ", "), 0, MAX_OPERANDS)
                after = rep(seq(", ", anyg), 0, MAX_OPERANDS)
                out.append(seq(f"{function}(", before, self.expr(cls, d + 1), after, ")"))
        return out

    # ── calls ────────────────────────────────────────────────────────────────────────────────

    def slot(self, s: Slot, d: int) -> Expr:
        if s.ranged and self.strict:
            return self.ranged(s)
        return self.expr(s.cls, d)

    def ranged(self, s: Slot) -> Ref:
        lo, hi = s.input.min, s.input.max
        key = f"r-{s.cls}-{lo}-{hi}"
        if key in self.rules:
            return Ref(key)
        names = self.names(s.cls, dynamic_only=True)
        if s.cls == "i":
            first = int(lo if lo is not None else 0)
            last = min(int(hi) if hi is not None else first + RANGED_INTS - 1, first + RANGED_INTS - 1)
            body = alt(words(str(n) for n in range(first, last + 1)), *names)
        elif s.cls == "vf":
            comp = self.rule("r-comp", alt(self.number(), *self.names("f", dynamic_only=True)))
            body = alt(seq("(", comp, ", ", comp, ", ", comp, ")"), comp, *names)
        elif hi is not None:  # a bounded float (a probability, a factor): tenths of its range
            span = float(hi) - float(lo or 0.0)
            body = alt(words(f"{float(lo or 0.0) + span * k / 10:g}" for k in range(11)), *names)
        else:  # the other float ranges of the table are [0, ∞)
            assert not lo, (s.input.name, lo)
            body = alt(self.number(), *names)
        return self.rule(key, body)

    def call(self, s: Signature, d: int, piped: bool = False) -> Ref:
        # The call is at depth d; its arguments are at d + 1.
        key = f"c-{s.function}-{'-'.join(x.cls for x in s.slots)}{'-p' if piped else ''}-{d}"
        if key in self.rules:
            return Ref(key)
        self.rules[key] = Chars("\\x00")
        given = [x for x in (s.slots[1:] if piped else s.slots) if x.cls != NONE]
        if s.function in table.SUGARS:  # T(g), T(g, x) or T(g, x, y, z): what all three shorthands take
            parts = [self.slot(x, d + 1) for x in given]
            g, (x, y, z) = ([], parts) if piped else ([parts[0]], parts[1:])
            rest = opt(", " if g else "", x, opt(", ", y, ", ", z))
            body = seq(s.function, "(", *g, rest, ")")
        elif s.positional_only:  # an overloaded function: every argument, by position
            body = seq(s.function, "(", *_commas([self.slot(x, d + 1) for x in given]), ")")
        else:
            # Required inputs (and a given optional geometry, such as switch's on_false) by position,
            # then the other inputs and the options by keyword.
            # The first one or two optional inputs may also go by position: `extrude(0.1)`.
            positional = [x for x in given if x.input.required or x.input.optional_geometry]
            keywords = [x for x in given if x not in positional]
            options = [seq(o.name, "=", words(format_option(c) for c in o.choices)) for o in s.options]
            # Not past a left-out input, though: curve_to_mesh(c, true) would give `true` as the profile.
            slots = list(s.slots)
            gap = next((i for i, x in enumerate(slots) if x.cls == NONE), len(slots))
            movable = len([x for x in keywords[:2] if slots.index(x) < gap])
            forms = []
            for k in range(min(2, movable) + 1):
                by_position = [self.slot(x, d + 1) for x in positional + keywords[:k]]
                kws = [seq(x.input.name, "=", self.slot(x, d + 1)) for x in keywords[k:]] + options
                forms.append(seq(*_commas(by_position), _keyword_tail(kws, first=not by_position)))
            body = seq(s.function, "(", alt(*forms), ")")
            if piped and not positional:
                body = alt(body, s.function)  # `|> fill` with nothing else to say
        self.rules[key] = body
        return Ref(key)

    # ── statements ───────────────────────────────────────────────────────────────────────────

    def new_name(self) -> Ref:
        banned = RESERVED | frozenset(self.scope.types) | self.scope.taken
        return self.rule(
            "new-name", excluding("a-z", "a-z0-9_", MAX_NEW_NAME, banned, self._rest("new-name", "a-z0-9_"))
        )

    def _rest(self, of: str, chars: str) -> Callable[[int], Expr]:
        """`[chars]{0,k}` as one shared rule a length (see cfg.excluding)."""
        return lambda k: rep(Chars(chars), 0, k) if k <= 0 else self.rule(f"{of}-rest-{k}", rep(Chars(chars), 0, k))

    def param_line(self) -> Expr:
        d = rep(Chars("0-9"), 1, 4)
        flt, integer = seq(d, ".", d), d
        label = seq(' "', rep(Chars("A-Za-z0-9 ,.'()\\-"), 1, MAX_LABEL), '"')
        group = seq(" @", self.rule("group", excluding("a-z", "a-z", 12, KEYWORDS, self._rest("group", "a-z"))))
        tail = seq(opt(label), opt(group), "\n")
        if self.strict:
            value = alt(flt, integer)
        else:
            value = alt(seq(flt, opt(" [", flt, ", ", flt, "]")), seq(integer, opt(" [", integer, ", ", integer, "]")))
        number = seq(value, tail)
        return seq("in ", self.new_name(), " = ", alt(number, seq(words(("true", "false")), tail)))

    def assign_line(self) -> Expr:
        value = alt(self.expr("geo"), self.expr("f"), self.expr("b"), self.expr("v"))
        return seq(self.new_name(), " = ", value, "\n")

    def out_line(self) -> Expr:
        return seq("out ", self.expr("geo"), "\n")


def _commas(items: list[Expr]) -> list[Expr]:
    out: list[Expr] = []
    for i, x in enumerate(items):
        out.extend([Lit(", "), x] if i else [x])
    return out


def _keyword_tail(kws: list[Expr], first: bool) -> Expr:
    # Each keyword at most once, in table order: k1? k2? … with the commas right whichever are given.
    if not kws:
        return seq("")
    if first:
        # (k1 (", " k2)? …) | (k2 …) | …: the first keyword given has no comma before it
        return opt(alt(*(seq(k, _keyword_tail(kws[i + 1 :], first=False)) for i, k in enumerate(kws))))
    return seq(*(opt(", ", k) for k in kws))


def _pipe_steps(have: str) -> list[Signature]:
    """Signatures that can take a value of class `have` as their first, piped argument."""
    fits = [
        s
        for s in signatures()
        if s.slots
        and s.slots[0].input.required
        and s.slots[0].cls in GEOMETRY_CLASSES
        and _covers(s.slots[0].cls, have)
    ]
    # The widest for each function and result: `T` on a mesh and `T` on any geometry are one step.
    best: dict[tuple[str, frozenset[str], tuple[str, ...]], Signature] = {}
    for s in fits:
        key = (s.function, s.result, tuple(x.cls for x in s.slots[1:]))
        best.setdefault(key, s)
    return list(best.values())


def _most_specific(result: frozenset[str]) -> list[str]:
    specific = sorted(c for c in result if c in GEOMETRY_CLASSES and c != "geo")
    return specific or (["geo"] if "geo" in result else [])


def _arith() -> dict[str, str]:
    from proc3d.ir.lower import _ARITH

    return _ARITH


def line_grammar(scope: Scope, strict: bool = False, statements: Iterable[str] = ("param", "assign", "out")) -> Grammar:
    """The grammar of the next line: a parameter, an assignment or the output, as allowed."""
    b = _Builder(scope, strict)
    kinds = set(statements)
    choices: list[Expr] = []
    if "param" in kinds:
        choices.append(b.param_line())
    if "assign" in kinds:
        choices.append(b.assign_line())
    if "out" in kinds:
        choices.append(b.out_line())
    rules = {"line": alt(*choices), **b.rules}
    return Grammar.of(rules, "line")
