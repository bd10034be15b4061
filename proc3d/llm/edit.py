"""`pcgc edit in.pcg "INSTRUCTION"`: a parametric or a structural edit of a program.

The model first says which kind the instruction needs (under a two-word grammar where the server
takes one):
- parametric: only parameter values change ("remove the arms" sets arms_on = false). The model
  answers `name = value` lines, under a grammar of the program's own parameter names and, for each,
  a literal of its type. Values are clamped to the slider's range (and said so), and written into the
  `in` lines' defaults; nothing else in the file changes.
- structural: a new program, generated like `pcgc generate` with the current program in the prompt
  and the instruction to keep its names.
The result must compile before anything is written; a failed edit leaves the file untouched.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, field

from proc3d.diagnostics import Diagnostic, PCGError, Source
from proc3d.driver import check_source
from proc3d.ir.core import ParamSpec, Program, Value, format_value
from proc3d.ir.types import BOOL, FLOAT, INT
from proc3d.llm import prompt as prompts
from proc3d.llm.cfg import Chars, Grammar, alt, rep, seq, words
from proc3d.llm.generate import Generator, Result, compile_errors, require_compiled

KINDS = ("parametric", "structural")


@dataclass
class Change:
    name: str
    old: Value
    new: Value
    note: str = ""  # what was done to the model's value (clamped into the range)


@dataclass
class EditResult:
    kind: str
    before: str
    after: str
    changes: list[Change] = field(default_factory=list)
    generation: Result | None = None

    def diff(self, path: str) -> str:
        lines = difflib.unified_diff(
            self.before.splitlines(keepends=True), self.after.splitlines(keepends=True), path, f"{path} (edited)"
        )
        return "".join(lines)


def parameter_table(program: Program) -> str:
    rows = []
    for p in program.params:
        rng = f" in [{format_value(p.min)}, {format_value(p.max)}]" if p.min is not None and p.max is not None else ""
        label = f' "{p.label}"' if p.label else ""
        rows.append(f"- {p.name} ({p.type}) = {format_value(p.default)}{rng}{label}")
    return "\n".join(rows) or "(none)"


def kind_grammar() -> str:
    return Grammar.of({"root": words(KINDS)}, "root").gbnf()


def values_grammar(program: Program) -> str:
    """`name = literal` lines, one to eight, over the program's parameters and their types."""
    number = seq(rep(Chars("0-9"), 1, 4), rep(seq(".", rep(Chars("0-9"), 1, 4)), 0, 1))
    signed = seq(rep("-", 0, 1), number)
    integer = seq(rep("-", 0, 1), rep(Chars("0-9"), 1, 4))
    lines = []
    for p in program.params:
        value = {BOOL: words(("true", "false")), INT: integer, FLOAT: signed}.get(p.type)
        if value is not None:
            lines.append(seq(p.name, " = ", value, "\n"))
    if not lines:
        raise PCGError(
            [
                Diagnostic(
                    "PCG611", "the program has no number or bool parameter to change", None, "ask for a structural edit"
                )
            ]
        )
    return Grammar.of({"root": rep(alt(*lines), 1, 8)}, "root").gbnf()


class Editor:
    def __init__(self, generator: Generator) -> None:
        self.gen = generator
        self.client = generator.client

    def edit(
        self, text: str, instruction: str, mode: str, filename: str = "in.pcg", kind: str | None = None
    ) -> EditResult:
        program = check_source(Source(text, filename))
        kind = kind or self.classify(program, text, instruction)
        if kind == "parametric" and program.params:
            return self.parametric(program, text, instruction)
        return self.structural(text, instruction, mode)

    def _ask(self, system: str, user: str, grammar: str, max_tokens: int) -> str:
        msgs = [{"role": "system", "content": system}, {"role": "user", "content": user}]
        if self.client.endpoint.grammar:
            return self.client.complete(prompts.chatml(msgs), max_tokens, grammar=grammar).text
        return self.client.chat(msgs, max_tokens).text

    def classify(self, program: Program, text: str, instruction: str) -> str:
        system = (
            "You sort edits of a parametric 3D program. 'parametric' means the edit only changes the values "
            "of existing parameters; 'structural' means parts must be added, removed or reshaped. Answer with one word."
        )
        user = f"Parameters:\n{parameter_table(program)}\n\nEdit: {instruction}\nparametric or structural?"
        reply = self._ask(system, user, kind_grammar(), 4).strip().lower()
        return "structural" if reply.startswith("structural") else "parametric"

    def parametric(self, program: Program, text: str, instruction: str) -> EditResult:
        system = (
            "You change parameter values of a parametric 3D program to carry out an edit. "
            "Answer with lines `name = value`, only for the parameters that change."
        )
        user = f"Parameters:\n{parameter_table(program)}\n\nEdit: {instruction}"
        reply = self._ask(system, user, values_grammar(program), 96)
        changes = apply_values(program, reply)
        after = rewrite_defaults(text, program, changes)
        errors = compile_errors(after)
        if errors:
            raise PCGError([Diagnostic("PCG610", "the edited program does not compile", None, errors.splitlines()[0])])
        return EditResult("parametric", text, after, changes)

    def structural(self, text: str, instruction: str, mode: str) -> EditResult:
        context = (
            f"Here is a PCG program:\n{text}\nRewrite the whole program to carry out this edit, keeping the names "
            "of the parts and parameters that stay: "
        )
        result = self.gen.generate(instruction, mode, context=context)
        require_compiled(result, self.gen.max_repairs)
        return EditResult("structural", text, result.program, generation=result)


def apply_values(program: Program, reply: str) -> list[Change]:
    """The `name = value` lines of a reply as changes, each checked against its parameter."""
    specs = {p.name: p for p in program.params}
    changes: dict[str, Change] = {}
    for m in re.finditer(r"^\s*([A-Za-z_]\w*)\s*=\s*(\S+)\s*$", reply, re.M):
        spec = specs.get(m.group(1))
        if spec is None:
            continue
        change = _coerce(spec, m.group(2))
        if change is not None and change.new != spec.default:
            changes[spec.name] = change
    if not changes:
        raise PCGError(
            [
                Diagnostic(
                    "PCG611",
                    "the model proposed no change to any parameter",
                    None,
                    "rephrase the edit, or name the parameter",
                )
            ]
        )
    return list(changes.values())


def _coerce(spec: ParamSpec, raw: str) -> Change | None:
    if spec.type == BOOL:
        return Change(spec.name, spec.default, raw == "true") if raw in ("true", "false") else None
    try:
        value: float | int = float(raw)
    except ValueError:
        return None
    note = ""
    if spec.min is not None and spec.max is not None:
        lo, hi = float(spec.min), float(spec.max)
        if not lo <= value <= hi:
            note = f"clamped from {raw} to the slider's range [{format_value(spec.min)}, {format_value(spec.max)}]"
            value = min(max(value, lo), hi)
    if spec.type == INT:
        value = round(value)
    return Change(spec.name, spec.default, value, note)


def rewrite_defaults(text: str, program: Program, changes: list[Change]) -> str:
    """The source with each changed parameter's default replaced in its `in` line, nothing else."""
    from proc3d.lang.rewrite import with_defaults

    return with_defaults(text, {c.name: c.new for c in changes}, program.source.filename if program.source else "")
