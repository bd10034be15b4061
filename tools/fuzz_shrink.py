"""Shrinking a failing PCG program to a minimal one, by delta debugging: lines, arguments, tokens.

The shrinker is a coroutine, so that whoever runs the candidates (tools/fuzz.py's worker pool,
with its time and memory limits) can shrink several findings at once:

    steps = shrink_steps(text, name, seconds=30)
    candidate = next(steps)                      # (text, name) to try
    while True:
        try:
            candidate = steps.send(still_fails(candidate))
        except StopIteration as stop:
            text, name, tests = stop.value
            break
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Generator

from pcg_mutate import calls, split_args, tokenize, untokenize

Candidate = tuple[str, str]  # (program text, file name)
Steps = Generator[Candidate, bool, tuple[str, str, int]]
DEFAULT_NAME = "fuzz.pcg"


class _Budget:
    def __init__(self, seconds: float) -> None:
        self.deadline = time.monotonic() + seconds
        self.tests = 0

    def left(self) -> bool:
        return time.monotonic() < self.deadline


def _ddmin(
    units: list[str], render: Callable[[list[str]], str], name: str, budget: _Budget
) -> Generator[Candidate, bool, list[str]]:
    """Delta debugging (complements only): the smallest sublist whose rendering still fails."""
    n = 2
    while len(units) >= 2 and budget.left():
        chunk = math.ceil(len(units) / n)
        for i in range(0, len(units), chunk):
            if not budget.left():
                return units
            rest = units[:i] + units[i + chunk :]
            budget.tests += 1
            if rest and (yield (render(rest), name)):
                units, n = rest, max(n - 1, 2)
                break
        else:
            if n >= len(units):
                break
            n = min(2 * n, len(units))
    return units


def _lines(units: list[str]) -> str:
    return "\n".join(units)


def _tokens(units: list[str]) -> str:
    return "".join(units)


def _by_arguments(text: str, name: str, budget: _Budget) -> Generator[Candidate, bool, str]:
    """Delta debugging over each call's arguments, widest call first: join(a, b, …, z) → join(q).

    Line-level shrinking cannot remove a line that a later line names; dropping the argument that
    names it first frees the line."""
    tried: set[str] = set()
    while budget.left():
        toks = tokenize(text)
        found = [(c, split_args(toks, c[1], c[2])) for c in calls(toks)]
        found = [(c, args) for c, args in found if len(args) > 1 and untokenize(toks[c[0] : c[2] + 1]) not in tried]
        if not found:
            return text
        (name_i, lo, hi), args = max(found, key=lambda f: len(f[1]))
        tried.add(untokenize(toks[name_i : hi + 1]))
        head, tail = untokenize(toks[: lo + 1]), untokenize(toks[hi:])

        def render(pieces: list[str], head: str = head, tail: str = tail) -> str:
            return head + ", ".join(pieces) + tail

        pieces = [untokenize(a).strip() for a in args]
        kept = yield from _ddmin(pieces, render, name, budget)
        text = render(kept)
    return text


def shrink_steps(text: str, name: str, seconds: float) -> Steps:
    """Yields candidates, receives whether each still fails; returns (text, name, tests run)."""
    budget = _Budget(seconds)
    budget.tests += 1
    if not (yield (text, name)):
        return text, name, budget.tests  # it does not reproduce (a slow case on a busy machine)
    if name != DEFAULT_NAME:
        budget.tests += 1
        if (yield (text, DEFAULT_NAME)):
            name = DEFAULT_NAME
    text = _lines((yield from _ddmin(text.split("\n"), _lines, name, budget)))
    text = yield from _by_arguments(text, name, budget)
    text = _lines((yield from _ddmin(text.split("\n"), _lines, name, budget)))  # lines that fed those arguments
    text = _tokens((yield from _ddmin([t.text for t in tokenize(text)], _tokens, name, budget)))
    tidy = "\n".join(ln.rstrip() for ln in text.split("\n") if ln.strip()) + "\n"
    if tidy != text and budget.left():
        budget.tests += 1
        if (yield (tidy, name)):
            text = tidy
    return text, name, budget.tests
