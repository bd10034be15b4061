"""A small context-free grammar model with two printers: GBNF (llama.cpp) and Lark (llguidance, vLLM,
Outlines, and lark itself).

The PCG grammars for constrained decoding (the plain one `pcgc grammar` exports, and the scoped
per-line ones the generator builds) are written once as `Grammar` values, so both dialects always
describe the same language. Character classes are given in regex syntax (`A-Za-z_`), which both
dialects share.
"""

from __future__ import annotations

import random
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass


@dataclass(frozen=True)
class Lit:
    text: str


@dataclass(frozen=True)
class Chars:
    spec: str  # the inside of a regex character class, e.g. "A-Za-z0-9_"
    negated: bool = False


@dataclass(frozen=True)
class Ref:
    name: str


@dataclass(frozen=True)
class Seq:
    items: tuple[Expr, ...]


@dataclass(frozen=True)
class Alt:
    items: tuple[Expr, ...]


@dataclass(frozen=True)
class Rep:
    item: Expr
    min: int
    max: int | None  # None: unbounded


Expr = Lit | Chars | Ref | Seq | Alt | Rep
# A choice among nothing: a rule with no way out. Grammar.of prunes every alternative that needs it.
NEVER = Ref("never")
Item = Expr | str  # a plain str in the builders below is a literal


def _e(x: Item) -> Expr:
    return Lit(x) if isinstance(x, str) else x


def seq(*items: Item) -> Expr:
    flat: list[Expr] = []
    for x in map(_e, items):
        flat.extend(y for y in (x.items if isinstance(x, Seq) else (x,)) if y != Lit(""))
    if not flat:
        return Lit("")
    return flat[0] if len(flat) == 1 else Seq(tuple(flat))


def alt(*items: Item) -> Expr:
    flat: list[Expr] = []
    for x in map(_e, items):
        for y in x.items if isinstance(x, Alt) else (x,):
            if y not in flat:
                flat.append(y)
    if not flat:
        return NEVER
    if Lit("") in flat:  # neither dialect likes an empty literal: an optional group says the same
        rest = [y for y in flat if y != Lit("")]
        return Rep(alt(*rest), 0, 1) if rest else Lit("")
    return flat[0] if len(flat) == 1 else Alt(tuple(flat))


def opt(*items: Item) -> Expr:
    return Rep(seq(*items), 0, 1)


def rep(item: Item, lo: int = 0, hi: int | None = None) -> Expr:
    if hi == 0:
        return Lit("")
    return Rep(_e(item), lo, hi)


def words(choices: Iterable[str]) -> Expr:
    """Exactly one of the given strings (longest first, so no dialect stops at a prefix)."""
    return alt(*sorted(set(choices), key=lambda w: (-len(w), w)))


def excluding(
    head: str, tail: str, max_len: int, banned: Iterable[str], rest: Callable[[int], Expr] | None = None
) -> Expr:
    """Identifiers `[head][tail]{0,max_len-1}` other than the banned ones (keywords, defined names).

    Neither dialect has negative lookahead, so this is the complement of a finite set, written as a
    walk down the trie of the banned words: at each node the identifier may stop (unless a banned word
    ends there), continue with a character that leaves the trie, or follow a child.

    `rest(k)` spells `[tail]{0,k}`, the free remainder after leaving the trie; by default inline.
    Over many banned words, name it as a rule instead: llama.cpp expands every inline `{0,k}` into
    rules of its own, and the scoped grammars' name rule (hundreds of them) crashed its server."""
    if rest is None:

        def rest(k: int) -> Expr:
            return rep(Chars(tail), 0, k)

    trie: dict[str, object] = {}
    for w in banned:
        if w and len(w) <= max_len and _fits(w, head, tail):
            node = trie
            for ch in w:
                node = node.setdefault(ch, {})  # type: ignore[assignment]
            node["$"] = {}

    def walk(node: Mapping[str, object], depth: int) -> Expr | None:
        # None: no identifier continues from here (a banned word ends at the length limit)
        klass = head if depth == 0 else tail
        children = sorted(k for k in node if k != "$")
        choices: list[Item] = []
        if depth > 0 and "$" not in node:
            choices.append(Lit(""))
        if depth < max_len:
            outside = _minus(klass, children)
            if outside is not None:
                choices.append(seq(Chars(outside), rest(max_len - depth - 1)))
            for ch in children:
                below = walk(node[ch], depth + 1)  # type: ignore[arg-type]
                if below is not None:
                    choices.append(seq(ch, below))
        return alt(*choices) if choices else None

    out = walk(trie, 0)
    if out is None:
        raise ValueError("every identifier is banned")
    return out


def _fits(word: str, head: str, tail: str) -> bool:
    return bool(re.fullmatch(f"[{head}][{tail}]*", word))


def _minus(klass: str, chars: list[str]) -> str | None:
    """The class `klass` without `chars`, spelled as a class both dialects read (None if empty)."""
    members = [chr(c) for c in range(32, 127) if re.fullmatch(f"[{klass}]", chr(c))]
    kept = [c for c in members if c not in chars]
    if not kept:
        return None
    return _spec(kept)


def _spec(chars: list[str]) -> str:
    # Compress runs (a-z) so the classes stay readable in both dialects.
    out, i = [], 0
    codes = sorted(ord(c) for c in chars)
    while i < len(codes):
        j = i
        while j + 1 < len(codes) and codes[j + 1] == codes[j] + 1:
            j += 1
        lo, hi = chr(codes[i]), chr(codes[j])
        out.append(_class_char(lo) if i == j else f"{_class_char(lo)}-{_class_char(hi)}")
        i = j + 1
    return "".join(out)


def _class_char(c: str) -> str:
    return "\\" + c if c in "\\]-^[" else c


@dataclass(frozen=True)
class Grammar:
    rules: tuple[tuple[str, Expr], ...]  # (name, body); the first rule is the root

    @staticmethod
    def of(rules: Mapping[str, Expr], root: str) -> Grammar:
        ordered = [(root, rules[root])] + [(k, v) for k, v in rules.items() if k != root]
        ordered.append((NEVER.name, NEVER))
        return Grammar(tuple(_reachable(_productive(ordered))))

    def gbnf(self) -> str:
        names = {n: ("root" if i == 0 else n.replace("_", "-")) for i, (n, _) in enumerate(self.rules)}
        return "".join(f"{names[n]} ::= {_gbnf(body, names, top=True)}\n" for n, body in self.rules)

    def lark(self) -> str:
        return _lark_grammar(self)


def _productive(rules: list[tuple[str, Expr]]) -> list[tuple[str, Expr]]:
    """Drop alternatives that can never finish (a rule with no way out, such as geometry of a kind no
    node makes): a decoder that walked into one could emit nothing valid."""
    cost = _min_costs(dict(rules))
    dead = float("inf")

    def prune(e: Expr) -> Expr | None:
        if isinstance(e, Ref):
            return e if cost[e.name] < dead else None
        if isinstance(e, Seq):
            items = [prune(x) for x in e.items]
            return None if any(x is None for x in items) else seq(*items)  # type: ignore[arg-type]
        if isinstance(e, Alt):
            kept = [x for x in map(prune, e.items) if x is not None]
            return alt(*kept) if kept else None
        if isinstance(e, Rep):
            item = prune(e.item)
            if item is None:
                return Lit("") if e.min == 0 else None
            return Rep(item, e.min, e.max)
        return e

    out = []
    for name, body in rules:
        if cost[name] < dead:
            pruned = prune(body)
            assert pruned is not None
            out.append((name, pruned))
    if not out or out[0][0] != rules[0][0]:
        raise ValueError("the grammar's root can never finish")
    return out


def _reachable(rules: list[tuple[str, Expr]]) -> list[tuple[str, Expr]]:
    table = dict(rules)
    seen: list[str] = []

    def refs(e: Expr) -> Iterable[str]:
        if isinstance(e, Ref):
            yield e.name
        elif isinstance(e, Seq | Alt):
            for x in e.items:
                yield from refs(x)
        elif isinstance(e, Rep):
            yield from refs(e.item)

    todo = [rules[0][0]]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        if name not in table:
            raise KeyError(f"grammar rule {name!r} is used but not defined")
        seen.append(name)
        todo.extend(reversed(list(refs(table[name]))))
    return [(n, table[n]) for n in sorted(seen, key=[r[0] for r in rules].index)]


_ESCAPES = {"\\": "\\\\", '"': '\\"', "\n": "\\n", "\r": "\\r", "\t": "\\t"}


def _quote(text: str) -> str:
    return '"' + "".join(_ESCAPES.get(c, c) for c in text) + '"'


def _gbnf(e: Expr, names: Mapping[str, str], top: bool = False) -> str:
    if isinstance(e, Lit):
        return _quote(e.text)
    if isinstance(e, Chars):
        return f"[{'^' if e.negated else ''}{e.spec}]"
    if isinstance(e, Ref):
        return names[e.name]
    if isinstance(e, Seq):
        body = " ".join(_gbnf(x, names) for x in e.items)
        return body if top else f"({body})"
    if isinstance(e, Alt):
        body = " | ".join(_gbnf(x, names) for x in e.items)
        return body if top else f"({body})"
    inner = _gbnf(e.item, names)
    if (e.min, e.max) == (0, 1):
        return inner + "?"
    if (e.min, e.max) == (0, None):
        return inner + "*"
    if (e.min, e.max) == (1, None):
        return inner + "+"
    return (
        inner
        + "{"
        + str(e.min)
        + ("," if e.max != e.min else "")
        + (str(e.max) if e.max not in (None, e.min) else "")
        + "}"
    )


class _LarkPrinter:
    """Lark has `x ~ m..n`, but expands it into every count as a separate alternative; long bounded
    repetitions are written as a chain of optional rules instead (what llama.cpp does for `x{m,n}`).
    Its dynamic Earley lexer also refuses terminals that match the empty string."""

    def __init__(self, names: Mapping[str, str]) -> None:
        self.names = names
        self.aux: list[str] = []
        self.helpers: dict[tuple[str, str], str] = {}

    def rule(self, e: Expr) -> str:
        return self.expr(e, top=True)

    def expr(self, e: Expr, top: bool = False) -> str:
        if isinstance(e, Lit):
            return _quote(e.text) if e.text else ""  # an empty rule body: Lark has no "" terminal
        if isinstance(e, Chars):
            return f"/[{'^' if e.negated else ''}{_slash(e.spec)}]/"
        if isinstance(e, Ref):
            return self.names[e.name]
        if isinstance(e, Seq | Alt):
            sep = " " if isinstance(e, Seq) else " | "
            body = sep.join(self.expr(x) for x in e.items)
            return body if top else f"({body})"
        if isinstance(e.item, Chars):  # a run of characters is one regex: far cheaper for the Earley parser
            c = e.item
            klass = f"[{'^' if c.negated else ''}{_slash(c.spec)}]"
            hi = "" if e.max is None else str(e.max)
            if e.min == 0:
                return self._optional(f"/{klass}{{1,{hi}}}/" if e.max != 1 else f"/{klass}/")
            return f"/{klass}{{{e.min},{hi}}}/"
        inner = self.expr(e.item)
        if e.max is None:
            return " ".join([inner] * e.min + [inner + "*"]) if e.min > 1 else inner + ("*" if e.min == 0 else "+")
        fixed = " ".join([inner] * e.min)
        extra = e.max - e.min
        if extra == 0:
            return fixed
        return f"{fixed} {self._up_to(inner, extra)}".strip()

    def _optional(self, inner: str) -> str:
        # `[x]` inside a rule makes Lark copy the rule once per combination of present and absent
        # items, exponential in their number; a nullable helper rule keeps it linear.
        key = (inner, "?")
        if key not in self.helpers:
            self.helpers[key] = f"_opt{len(self.helpers)}"
            self.aux.append(f"{self.helpers[key]}: | {inner}\n")
        return self.helpers[key]

    def _power(self, inner: str, count: int) -> str:
        # exactly `count` copies (a power of two), as a rule of two halves
        key = (inner, str(count))
        if key not in self.helpers:
            self.helpers[key] = f"_pow{len(self.helpers)}"
            half = inner if count == 1 else self._power(inner, count // 2)
            self.aux.append(f"{self.helpers[key]}: {half}" + (f" {half}" if count > 1 else "") + "\n")
        return self.helpers[key]

    def _up_to(self, inner: str, extra: int) -> str:
        # 0..extra copies as optional powers of two (1, 2, 4, …) plus the remainder: their subset sums
        # are exactly 0..extra, in O(log extra) rules where a chain of optionals would take `extra`.
        parts, power, total = [], 1, 0
        while total + power <= extra:
            parts.append(self._optional(self._power(inner, power)))
            total += power
            power *= 2
        if extra > total:
            parts.append(self._up_to(inner, extra - total))
        return " ".join(parts)


def _slash(spec: str) -> str:
    return spec.replace("/", "\\/")  # a Lark regex literal ends at an unescaped slash


def _lark_grammar(g: Grammar) -> str:
    names = {n: ("start" if i == 0 else n.replace("-", "_").lower()) for i, (n, _) in enumerate(g.rules)}
    printer = _LarkPrinter(names)
    text = "".join(f"{names[n]}: {printer.rule(body)}\n" for n, body in g.rules)
    return text + "".join(printer.aux)


def sample(g: Grammar, rng: random.Random, budget: int = 60) -> str:
    """A random string of the grammar's language (for property tests of what a grammar admits).

    Alternatives are picked at random while the budget lasts, then by the shortest way out, so the
    walk always ends; repetitions take a few items at random."""
    rules = dict(g.rules)
    cost = _min_costs(rules)
    out: list[str] = []

    def walk(e: Expr, left: int) -> None:
        if isinstance(e, Lit):
            out.append(e.text)
        elif isinstance(e, Chars):
            members = [chr(c) for c in range(32, 127) if bool(re.fullmatch(f"[{e.spec}]", chr(c))) != e.negated]
            out.append(rng.choice(members or ["\n"]))
        elif isinstance(e, Ref):
            walk(rules[e.name], left - 1)
        elif isinstance(e, Seq):
            for x in e.items:
                walk(x, left)
        elif isinstance(e, Alt):
            options = list(e.items) if left > 0 else [min(e.items, key=lambda x: _cost(x, cost))]
            walk(rng.choice(options), left)
        else:
            hi = e.min + 2 if e.max is None else min(e.max, e.min + 2)
            for _ in range(rng.randint(e.min, hi) if left > 0 else e.min):
                walk(e.item, left)

    walk(rules[g.rules[0][0]], budget)
    return "".join(out)


def _cost(e: Expr, cost: Mapping[str, float]) -> float:
    if isinstance(e, Lit | Chars):
        return 1
    if isinstance(e, Ref):
        return cost[e.name] + 1
    if isinstance(e, Seq):
        return sum(_cost(x, cost) for x in e.items)
    if isinstance(e, Alt):
        return min(_cost(x, cost) for x in e.items)
    return e.min * _cost(e.item, cost) if e.min else 0


def _min_costs(rules: Mapping[str, Expr]) -> dict[str, float]:
    cost = {n: float("inf") for n in rules}
    changed = True
    while changed:
        changed = False
        for n, body in rules.items():
            c = _cost(body, cost)
            if c < cost[n]:
                cost[n], changed = c, True
    return cost
