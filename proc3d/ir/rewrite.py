"""Pattern rewriting over the hash-consed graph, in the manner of tinygrad's PatternMatcher.

A `Rule` pairs a `Pat` with a function of the pattern's named captures (capture the matched op
itself by naming the outer pattern); the function returns the replacement op, or None to decline.
`graph_rewrite` applies a rule table bottom-up until nothing changes, carrying part names and source
spans over to the replacements.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from proc3d.ir.core import Op, Program, toposort

_UNSET: Any = object()


@dataclass(frozen=True)
class Pat:
    op: str | tuple[str, ...] | None = None  # op name(s); None matches any op
    src: tuple[Pat, ...] | None = None  # operand patterns; None matches any operands
    name: str | None = None  # capture the matched op under this name
    value: Any = _UNSET  # for consts: the value to match
    commutative: bool = False  # try the two operands in both orders

    def match(self, op: Op, caps: dict[str, Op]) -> bool:
        if self.op is not None and op.name not in ((self.op,) if isinstance(self.op, str) else self.op):
            return False
        if self.value is not _UNSET and not (op.is_const and _same_value(op.value, self.value)):
            return False
        if self.name is not None:
            if self.name in caps and caps[self.name] is not op:
                return False
            caps[self.name] = op
        if self.src is None:
            return True
        if len(self.src) != len(op.operands):
            return False
        orders = [op.operands]
        if self.commutative and len(op.operands) == 2:
            orders.append(op.operands[::-1])
        for operands in orders:
            trial = dict(caps)
            if all(p.match(o, trial) for p, o in zip(self.src, operands, strict=True)):
                caps.update(trial)
                return True
        return False


def _same_value(a: object, b: object) -> bool:
    if isinstance(a, tuple) and isinstance(b, tuple):
        return all(_same_value(x, y) for x, y in zip(a, b, strict=True))
    return (not isinstance(a, bool) and not isinstance(b, bool) and a == b) or (a is b)


def var(name: str) -> Pat:
    return Pat(name=name)


def cst(value: Any = _UNSET, name: str | None = None) -> Pat:
    return Pat("const", name=name, value=value)


@dataclass(frozen=True)
class Rule:
    name: str
    pat: Pat
    fn: Callable[..., Op | None]


def apply_rules(op: Op, rules: Sequence[Rule]) -> tuple[Op, str] | None:
    for rule in rules:
        caps: dict[str, Op] = {}
        if rule.pat.match(op, caps):
            out = rule.fn(**caps)
            if out is not None and out is not op:
                return out, rule.name
    return None


# Given an op and the op it became once its operands were rewritten, the op to keep (for example
# with the narrower type its node gives the narrower operands: proc3d.ir.build.retyped).
Retype = Callable[[Op, Op], Op]


def graph_rewrite(
    program: Program,
    rules: Sequence[Rule],
    max_steps: int = 64,
    trace: list[str] | None = None,
    retype: Retype | None = None,
) -> Program:
    """Rewrite every op of `program` with `rules`; `trace`, if given, collects the rules that fired.
    The engine knows no node table: `retype` is how a caller re-derives a rewritten op's type."""
    memo: dict[Op, Op] = {}
    names = dict(program.names)
    spans = dict(program.spans)

    def carry(old: Op, new: Op) -> None:
        if old in names and new not in names:
            names[new] = names[old]
        if old in spans:
            # A rule may build several ops (a lowering); all of them were written where `old` was.
            for o in toposort([new], known=spans):
                spans[o] = spans[old]

    def settle(op: Op) -> Op:
        # Rewrite operands first (iteratively: graphs can be deep), then apply rules to a fixpoint.
        for o in toposort([op], known=memo):
            new = o.replace(tuple(memo[x] for x in o.operands)) if o.operands else o
            if retype is not None and new is not o:
                new = retype(o, new)
            carry(o, new)
            for _ in range(max_steps):
                step = apply_rules(new, rules)
                if step is None:
                    break
                if trace is not None:
                    trace.append(step[1])
                nxt = step[0] if step[0] in memo else settle(step[0])
                carry(new, nxt)
                new = nxt
            memo[o] = new
            memo.setdefault(new, new)
        return memo[op]

    for op in program.body:
        settle(op)
    out = memo[program.output]
    body = _ordered(memo[o] for o in program.body)
    return program.with_(body=body, output=out, names=names, spans=spans)


def _ordered(roots: Any) -> tuple[Op, ...]:
    return tuple(toposort(list(roots)))
