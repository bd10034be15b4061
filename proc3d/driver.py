"""The compile driver: source text → checked Program → target output. Shared by the API and `pcgc`."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping

from proc3d import backends
from proc3d.diagnostics import Diagnostics, PCGError, Source
from proc3d.ir.core import Program
from proc3d.ir.lower import lower
from proc3d.ir.passes import PipelineOptions, run_pipeline, specialize
from proc3d.lang import ast
from proc3d.lang.parser import parse_source, read_source


def parse(text: str, filename: str = "<input>") -> ast.Module:
    return parse_source(Source(text, filename))


def lower_source(source: Source) -> Program:
    """Parse and lower, before any pass. Raises PCGError; warnings ride on the Program."""
    module = parse_source(source)
    try:
        program, diags = lower(module, source)
    except RecursionError:
        d = Diagnostics(source)
        d.error("PCG008", "expression nested too deeply", None, "split it into named steps, one per line")
        raise PCGError(d.items, source) from None
    return program.with_(warnings=tuple(diags.warnings))


def check_source(source: Source, after: str | None = None) -> Program:
    program = lower_source(source)
    return run_pipeline(program, PipelineOptions(after=after))


def unknown_target(name: str, source: Source | None) -> PCGError:
    d = Diagnostics(source)
    names = backends.available()
    from proc3d.diagnostics import did_you_mean

    hint = did_you_mean(name, names)
    listing = ", ".join(names)
    d.error("PCG300", f"unknown target '{name}'", None, f"{hint} (targets: {listing})" if hint else f"targets: {listing}")
    return PCGError(d.items, source)


def compile_program(
    source: Source, target: str, params: Mapping[str, object] | None = None, after: str | None = None
) -> tuple[Program, str | bytes]:
    tgt = backends.get(target)
    if tgt is None:
        raise unknown_target(target, source)
    program = lower_source(source)
    d = Diagnostics(source)
    values = specialize.check_values(program, params or {}, d)
    d.raise_if_errors()
    opts = PipelineOptions(native=tgt.native, values=values if (tgt.baked or values) else None, bake=tgt.baked, after=after)
    program = run_pipeline(program, opts)
    return program, tgt.emit(program)


def compile(  # noqa: A001 - the public name the issue asks for
    text: str, target: str, params: Mapping[str, object] | None = None, filename: str = "<input>"
) -> str | bytes:
    return compile_program(Source(text, filename), target, params)[1]


def write_atomic(path: str, data: str | bytes) -> None:
    """Write the whole file or nothing: a temporary file beside it, then a rename."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".pcgc-", dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data.encode("utf-8") if isinstance(data, str) else data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


__all__ = ["check_source", "compile", "compile_program", "lower_source", "parse", "read_source", "write_atomic"]
