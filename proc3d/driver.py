"""The compile driver: source text → checked Program → target output. Shared by the API and `pcgc`."""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator, Mapping

from proc3d import backends
from proc3d.backends import support
from proc3d.diagnostics import Diagnostic, Diagnostics, PCGError, Source, Span, merged, too_deep
from proc3d.ir import compute, ranges
from proc3d.ir.core import Program
from proc3d.ir.lower import lower
from proc3d.ir.passes import PipelineOptions, dce, fold, run_pipeline, specialize
from proc3d.ir.passes import ranges as ranges_pass
from proc3d.lang import ast
from proc3d.lang.parser import parse_source, read_source


def parse(text: str, filename: str = "<input>") -> ast.Module:
    return parse_source(Source(text, filename))


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector while a phase allocates many small acyclic objects.

    Parsing and lowering create hundreds of thousands of tokens, trees and ops and free none of them;
    every generation-2 collection rescans them all, which made a 10,000-node program's parse grow
    faster than linearly. Reference counting still frees everything; collection resumes after."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def lower_source(source: Source) -> Program:
    """Parse and lower, before any pass. Raises PCGError; warnings ride on the Program."""
    with gc_paused():
        return _lower_source(source)


def _lower_source(source: Source) -> Program:
    module = parse_source(source)  # the parser and the lowering report PCG008 per statement
    program, diags = lower(module, source)
    return program.with_(warnings=tuple(diags.warnings))


@contextlib.contextmanager
def nesting_guard(program: Program) -> Iterator[None]:
    """Passes and emitters that walk the graph recursively: a graph deeper than Python's recursion
    allows is PCG008 at the statement of its deepest op, never a RecursionError."""
    try:
        yield
    except RecursionError:
        hint = "build it from fewer, wider steps: join(a, b, c) rather than join(join(a, b), c)"
        raise PCGError([too_deep(_deepest_span(program), hint)], program.source) from None


def _deepest_span(program: Program) -> Span | None:
    # The expression nested deepest within its own text (operands whose span lies inside the op's),
    # then the one deepest in the whole graph (a chain of statements, each using the last).
    spans = program.spans
    local: dict[object, int] = {}
    whole: dict[object, int] = {}
    best: tuple[int, int] = (0, 0)
    found: Span | None = None
    for op in program.body:  # operands come first
        whole[op] = 1 + max((whole.get(o, 0) for o in op.operands), default=0)
        span = spans.get(op)
        if span is None:
            continue
        inner = [local.get(o, 0) for o in op.operands if o in spans and _inside(spans[o], span)]
        local[op] = 1 + max(inner, default=0)
        if (local[op], whole[op]) > best:
            best, found = (local[op], whole[op]), span
    return found


def _inside(a: Span, b: Span) -> bool:
    return (b.line, b.col) <= (a.line, a.col) and (a.end_line, a.end_col) <= (b.end_line, b.end_col)


def check_source(source: Source, after: str | None = None, at_defaults: bool = True) -> Program:
    """Lower and run the passes; also look at the program with its default values (warnings only,
    PCG102; the editor skips that with `at_defaults=False`: its model reports them at the values shown)."""
    return check_lowered(lower_source(source), after, at_defaults)


def check_lowered(lowered: Program, after: str | None = None, at_defaults: bool = True) -> Program:
    """check_source from a program lower_source made (the fuzzer lowers once for every phase)."""
    with gc_paused(), nesting_guard(lowered):
        program = run_pipeline(lowered, PipelineOptions(after=after))
        if after is not None:
            return program
        extra = _ineffective_params(lowered, program)
        if at_defaults:
            extra += _default_range_warnings(program)
    return program.with_(warnings=merged(program.warnings, extra))


def _ineffective_params(lowered: Program, final: Program) -> list[Diagnostic]:
    # A parameter the output used before folding, but not after: every use folded to a constant.
    def live_params(p: Program) -> set[str]:
        return {str(op.attr("name")) for op in p.live() if op.name == "param"}

    gone = live_params(lowered) - live_params(final)
    return [
        Diagnostic(
            "PCG104",
            f"parameter '{p.name}' has no effect: every expression that uses it folds to a constant",
            p.span,
            "check the logic it feeds (for example `x or true`), or remove the parameter",
            severity="warning",
        )
        for p in lowered.params
        if p.name in gone
    ]


def _default_range_warnings(program: Program) -> list[Diagnostic]:
    # Bake the defaults: what a node does with them outside its range (PCG110), or a result no
    # socket holds (PCG034, which every baked target would refuse), is worth saying at check time.
    # The program is already verified and folded: only the passes that binding adds are run.
    try:
        baked = dce.run(fold.run(ranges_pass.run(dce.run(fold.run(specialize.run(program, {}, bake=True))))))
    except PCGError as err:
        found = [d for d in err.diagnostics if d.code == compute.CODE]
    else:
        found = [w for w in baked.warnings if w.code == ranges.CODE]
    return [
        Diagnostic("PCG102", f"with the default parameters, {d.message}", d.span, d.help, severity="warning")
        for d in found
    ]


def unknown_target(name: str, source: Source | None) -> PCGError:
    d = Diagnostics(source)
    names = backends.available()
    from proc3d.diagnostics import did_you_mean

    hint = did_you_mean(name, names)
    listing = ", ".join(names)
    d.error(
        "PCG300",
        f"unknown target '{name}'",
        None,
        f"{hint} (targets: {listing})" if hint else f"targets: {listing}",
    )
    return PCGError(d.items, source)


def compile_program(
    source: Source,
    target: str,
    params: Mapping[str, object] | None = None,
    after: str | None = None,
    unsupported: str = "error",
) -> tuple[Program, str | bytes]:
    """`unsupported` is what a node the target cannot express does (proc3d.backends.support):
    "error" (PCG340), "warn" (baked where its inputs are constant, with a warning) or "ignore"."""
    if backends.get(target) is None:
        raise unknown_target(target, source)
    return compile_lowered(lower_source(source), target, params, after, unsupported)


def compile_lowered(
    program: Program,
    target: str,
    params: Mapping[str, object] | None = None,
    after: str | None = None,
    unsupported: str = "error",
) -> tuple[Program, str | bytes]:
    """compile_program from a program lower_source made: Programs are immutable, so one lowering
    serves every target."""
    tgt = backends.get(target)
    if tgt is None:
        raise unknown_target(target, program.source)
    d = Diagnostics(program.source)
    values = specialize.check_values(program, params or {}, d)
    d.raise_if_errors()
    opts = PipelineOptions(
        native=tgt.native, values=values if (tgt.baked or values) else None, bake=tgt.baked, after=after
    )
    with gc_paused(), nesting_guard(program):
        program = run_pipeline(program, opts)
        if after is None:
            program = support.check(tgt, program, unsupported)  # one PCG340 per refused node
    if tgt.sliders:
        program = program.with_(warnings=program.warnings + tuple(_unbounded_sliders(program, target)))
    with nesting_guard(program):
        return program, tgt.emit(program)


def _unbounded_sliders(program: Program, target: str) -> list[Diagnostic]:
    return [
        Diagnostic(
            "PCG320",
            f"parameter '{p.name}' has no range: its {target} slider will be unbounded",
            p.span,
            f"give it one: in {p.name} = {p.default} [min, max]",
            severity="warning",
        )
        for p in program.params
        if p.type.name in ("float", "int") and p.min is None
    ]


def compile(
    text: str,
    target: str,
    params: Mapping[str, object] | None = None,
    filename: str = "<input>",
    unsupported: str = "error",
) -> str | bytes:
    return compile_program(Source(text, filename), target, params, unsupported=unsupported)[1]


__all__ = [
    "check_lowered",
    "check_source",
    "compile",
    "compile_lowered",
    "compile_program",
    "lower_source",
    "parse",
    "read_source",
]
