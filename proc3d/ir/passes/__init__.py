"""The IR passes, one file each, and the pipeline that runs them in order.

    verify → fold → verify → dce → legalize → fold → dce
           → specialize → fold → dce → ranges → fold → dce → verify

`legalize` runs when a target is known; `specialize` when parameters are bound (baked targets,
`--set`), with `ranges` after it: what a bound value puts outside a node's range is handled as
Blender handles it (a warning), not refused as a literal is. `pcgc ir --after NAME` prints the
program right after the first run of pass NAME.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from proc3d.ir.core import Program, Value
from proc3d.ir.passes import dce, fold, legalize, ranges, specialize, verify

PASS_NAMES = ("lower", verify.NAME, fold.NAME, dce.NAME, legalize.NAME, specialize.NAME, ranges.NAME)


@dataclass(frozen=True)
class PipelineOptions:
    native: frozenset[str] | None = None  # run legalize with these native nodes (None: skip legalize)
    values: Mapping[str, Value] | None = None  # run specialize with these checked values
    bake: bool = True
    after: str | None = None  # stop right after this pass


@dataclass
class _Runner:
    program: Program
    opts: PipelineOptions
    done: bool = False
    trace: list[str] = field(default_factory=list)

    def step(self, name: str, fn: Callable[[Program], Program]) -> None:
        if self.done:
            return
        self.program = fn(self.program)
        self.trace.append(name)
        if self.opts.after == name:
            self.done = True


def run_pipeline(program: Program, opts: PipelineOptions | None = None) -> Program:
    opts = opts or PipelineOptions()
    if opts.after == "lower":
        return program
    r = _Runner(program, opts)
    r.step(verify.NAME, verify.run)
    r.step(fold.NAME, fold.run)
    r.step(verify.NAME + "#folded", verify.run)  # folded constants may be out of an input's range
    r.step(dce.NAME, dce.run)
    if opts.native is not None or opts.after == legalize.NAME:
        native = opts.native or frozenset()
        r.step(legalize.NAME, lambda p: legalize.run(p, native))
        r.step(fold.NAME + "#2", fold.run)
        r.step(dce.NAME + "#2", dce.run)
    if opts.values is not None or opts.after in (specialize.NAME, ranges.NAME):
        values = opts.values or {}
        r.step(specialize.NAME, lambda p: specialize.run(p, values, opts.bake))
        r.step(fold.NAME + "#3", fold.run)
        r.step(dce.NAME + "#ranges", dce.run)  # a branch folded away is not looked at
        r.step(ranges.NAME, ranges.run)  # bound values may put an input out of its range
        r.step(fold.NAME + "#4", fold.run)
        r.step(dce.NAME + "#3", dce.run)
        r.step(verify.NAME + "#2", lambda p: verify.run(p, check_ranges=False))  # `ranges` settled them
    return r.program


__all__ = ["PASS_NAMES", "PipelineOptions", "run_pipeline"]
