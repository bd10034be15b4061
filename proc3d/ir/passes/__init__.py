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
from dataclasses import dataclass

from proc3d.ir.core import Program, Value
from proc3d.ir.passes import dce, fold, legalize, ranges, specialize, verify


@dataclass(frozen=True)
class PipelineOptions:
    native: frozenset[str] | None = None  # run legalize with these native nodes (None: skip legalize)
    values: Mapping[str, Value] | None = None  # run specialize with these checked values
    bake: bool = True
    after: str | None = None  # stop right after this pass


@dataclass(frozen=True)
class Stage:
    """One run of a pass. `name` is the pass's for its first run (what `pcgc ir --after` takes),
    with a #suffix for the later ones; `when` names the part of the pipeline it belongs to."""

    name: str
    run: Callable[[Program, PipelineOptions], Program]
    when: str = "always"  # "always", "target" (legalize: a target is known) or "values" (bound)


# The pipeline, declared once: the CLI's `--after` choices and the docs read it from here.
PIPELINE: tuple[Stage, ...] = (
    Stage(verify.NAME, lambda p, o: verify.run(p)),
    Stage(fold.NAME, lambda p, o: fold.run(p)),
    Stage(verify.NAME + "#folded", lambda p, o: verify.run(p)),  # folded constants may be out of an input's range
    Stage(dce.NAME, lambda p, o: dce.run(p)),
    Stage(legalize.NAME, lambda p, o: legalize.run(p, o.native or frozenset()), "target"),
    Stage(fold.NAME + "#2", lambda p, o: fold.run(p), "target"),
    Stage(dce.NAME + "#2", lambda p, o: dce.run(p), "target"),
    Stage(specialize.NAME, lambda p, o: specialize.run(p, o.values or {}, o.bake), "values"),
    Stage(fold.NAME + "#3", lambda p, o: fold.run(p), "values"),
    Stage(dce.NAME + "#ranges", lambda p, o: dce.run(p), "values"),  # a branch folded away is not looked at
    Stage(ranges.NAME, lambda p, o: ranges.run(p), "values"),  # bound values may put an input out of range
    Stage(fold.NAME + "#4", lambda p, o: fold.run(p), "values"),
    Stage(dce.NAME + "#3", lambda p, o: dce.run(p), "values"),
    Stage(verify.NAME + "#2", lambda p, o: verify.run(p, check_ranges=False), "values"),  # `ranges` settled them
)

# What `--after` takes: the lowering, then each pass by the name of its first run.
PASS_NAMES: tuple[str, ...] = ("lower", *dict.fromkeys(s.name for s in PIPELINE if "#" not in s.name))


def _runs(stage: Stage, opts: PipelineOptions) -> bool:
    if stage.when == "target":
        return opts.native is not None or opts.after == legalize.NAME
    if stage.when == "values":
        return opts.values is not None or opts.after in (specialize.NAME, ranges.NAME)
    return True


def run_pipeline(program: Program, opts: PipelineOptions | None = None) -> Program:
    opts = opts or PipelineOptions()
    if opts.after == "lower":
        return program
    for stage in PIPELINE:
        if _runs(stage, opts):
            program = stage.run(program, opts)
            if opts.after == stage.name:
                break
    return program


__all__ = ["PASS_NAMES", "PIPELINE", "PipelineOptions", "Stage", "run_pipeline"]
