"""The one check a target's refusals go through, before it emits (sqlglot's `unsupported` level).

Every target says which nodes of the legalized program it cannot express (`Target.supports`);
`check` turns each refusal into the same PCG340 — naming the node and the target, saying why, at
the refused node's own span — whatever the target. The level decides what happens to them:

- `error` (the default): every refusal is an error; nothing is emitted.
- `warn`: a refused node whose inputs are all constant is baked — computed by the reference
  evaluator and handed to the target as a constant mesh (a `baked` op) — with a PCG340 warning. A
  node that depends on a parameter stays an error that says so: baking it would freeze its slider.
  So does one the target cannot hold baked (`Target.holds_baked`), or that is not a mesh.
- `ignore`: as `warn`, without the warnings. Never silently wrong: what cannot be baked is still
  an error, and nothing is dropped.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, NoReturn, Protocol, TypeVar

from proc3d.diagnostics import Diagnostic, PCGError, Span
from proc3d.ir.core import Op, Program, toposort
from proc3d.ir.types import GeometryType

if TYPE_CHECKING:
    from proc3d.backends import Reason

LEVELS = ("error", "warn", "ignore")
T = TypeVar("T")
BAKED = "baked"  # the op a baked node becomes: attribute "mesh" holds its vertices and faces (JSON)


class Contract(Protocol):
    """What `check` reads of a target (a `Target` is one)."""

    @property
    def name(self) -> str: ...
    @property
    def supports(self) -> Callable[[Op], Reason | None]: ...
    @property
    def supports_in(self) -> Callable[[Program], Mapping[Op, Reason]] | None: ...
    @property
    def holds_baked(self) -> bool: ...


@dataclass(frozen=True)
class Expresses:
    """A contract on its own, for code that emits a target's graph without the target (render)."""

    name: str
    supports: Callable[[Op], Reason | None]
    supports_in: Callable[[Program], Mapping[Op, Reason]] | None = None
    holds_baked: bool = False


def evaluated(op: Op) -> Reason | None:
    """`supports` of the targets written from the reference evaluator's mesh (obj, stl, ply, gltf,
    glb, usd): what the evaluator computes, which is every node once legalized."""
    from proc3d.backends import Reason
    from proc3d.geometry.evaluate import computes

    if computes(op):
        return None
    return Reason("the reference evaluator cannot compute it", "the `ir` target still compiles the program")


def refusals(target: Contract, program: Program) -> list[tuple[Op, Reason]]:
    """The live ops `target` cannot express, in program order, each with its reason."""
    in_context = target.supports_in(program) if target.supports_in is not None else {}
    found = []
    for op in program.live():
        reason = None if op.name == BAKED else target.supports(op) or in_context.get(op)
        if reason is not None:
            found.append((op, reason))
    return found


def check(target: Contract, program: Program, unsupported: str = "error") -> Program:
    """`program` as `target` can emit it: unchanged when it supports every node; else refused
    (PCGError, PCG340) or, at `warn`/`ignore`, with the refused nodes baked where they can be."""
    if unsupported not in LEVELS:
        raise ValueError(f"unsupported must be one of {', '.join(LEVELS)}, not {unsupported!r}")
    refused = refusals(target, program)
    if not refused:
        return program
    errors: list[Diagnostic] = []
    warnings: list[Diagnostic] = []
    baked: dict[Op, Op] = {}
    for op, reason in reversed(refused):  # users first: a node inside a baked subtree goes with it
        if any(op in toposort([b]) for b in baked):
            continue
        if unsupported == "error":
            errors.append(_refusal(target, program, op, reason))
            continue
        bake = _why_not_baked(target, op, reason) or _bake(program, op)
        if isinstance(bake, str):
            errors.append(_refusal(target, program, op, reason, bake))
            continue
        baked[op] = bake
        if unsupported == "warn":
            note = _refusal(target, program, op, reason, "baked into a mesh at its constant inputs")
            warnings.append(dataclasses.replace(note, severity="warning"))
    if errors:
        raise PCGError(sorted(errors, key=_position), program.source)
    out = substitute(program, baked)
    if refusals(target, out):  # what the baked mesh is used as may still be refused: never emit it
        refuse(target, out)
    return out.with_(warnings=out.warnings + tuple(sorted(warnings, key=_position)))


def refuse(target: Contract, program: Program) -> NoReturn:
    """Raise the PCG340 errors of everything `target` refuses in `program` (which it does)."""
    errors = [_refusal(target, program, op, reason) for op, reason in refusals(target, program)]
    assert errors, "refuse() of a program the target supports"
    raise PCGError(sorted(errors, key=_position), program.source)


def _refusal(target: Contract, program: Program, op: Op, reason: Reason, more: str = "") -> Diagnostic:
    message = f"target {target.name} cannot express '{op.name}': {reason.why}" + (f"; {more}" if more else "")
    return Diagnostic("PCG340", message, span_of(program, op), reason.hint or None)


def span_of(program: Program, op: Op) -> Span | None:
    """The refused op's own span; an op a lowering made without one is shown where the nearest
    op using it was written (what the user wrote that became it), never at one of its operands."""
    spans = program.spans
    if op in spans:
        return spans[op]
    users: dict[Op, list[Op]] = {}
    for o in program.live():
        for x in o.operands:
            users.setdefault(x, []).append(o)
    frontier, seen = [op], {op}
    while frontier:
        nxt = []
        for o in frontier:
            for u in users.get(o, ()):
                if u in spans:
                    return spans[u]
                if u not in seen:
                    seen.add(u)
                    nxt.append(u)
        frontier = nxt
    return None


def _position(d: Diagnostic) -> tuple[int, int]:
    return (d.span.line, d.span.col) if d.span is not None else (0, 0)


def _why_not_baked(target: Contract, op: Op, reason: Reason) -> str:
    params = sorted({str(o.attr("name")) for o in toposort([op]) if o.name == "param"})
    if params:
        names = ", ".join(f"'{p}'" for p in params)
        sliders = "its slider" if len(params) == 1 else "their sliders"
        return f"it depends on parameter{'s' if len(params) > 1 else ''} {names}, and baking it would freeze {sliders}"
    if not target.holds_baked:
        return f"target {target.name} cannot hold a baked mesh either"
    if not reason.bakeable:
        return "baking it into a mesh would not express it either"
    if not isinstance(op.type, GeometryType):
        return "only geometry can be baked, and it is a value"
    return ""


def _bake(program: Program, op: Op) -> Op | str:
    # The reference evaluator computes the subtree (its inputs are all constant), instances realized.
    from proc3d.geometry.evaluate import Evaluator
    from proc3d.geometry.operations import realize

    sub = program.with_(body=tuple(toposort([op])), output=op, params=())
    geo = realize(Evaluator(sub).run({}))
    if geo.curves is not None:
        return "it makes curves, and only a mesh can be baked"
    mesh = geo.mesh
    vertices = [] if mesh is None else [[float(c) for c in v] for v in mesh.vertices]
    faces = [] if mesh is None else [[int(i) for i in f] for f in mesh.faces]
    data = json.dumps({"vertices": vertices, "faces": faces}, separators=(",", ":"))
    return Op.make(BAKED, (), {"mesh": data, "node": op.name}, op.type)


def baked_mesh(op: Op) -> tuple[list[tuple[float, float, float]], list[list[int]]]:
    """A `baked` op's vertices and faces (corner indices into the vertices), for an emitter."""
    assert op.name == BAKED, op
    data = json.loads(str(op.attr("mesh")))
    return [(v[0], v[1], v[2]) for v in data["vertices"]], data["faces"]


def substitute(program: Program, replaced: Mapping[Op, Op]) -> Program:
    """`program` with each op of `replaced` swapped for its replacement (names and spans kept)."""
    if not replaced:
        return program
    memo: dict[Op, Op] = dict(replaced)
    for op in program.body:
        if op not in memo:
            new = op.replace(tuple(memo.get(o, o) for o in op.operands)) if op.operands else op
            memo[op] = new
    names = _carried(program.names, memo)
    spans = _carried(program.spans, memo)
    output = memo[program.output]
    return program.with_(body=tuple(toposort([output])), output=output, names=names, spans=spans)


def _carried(table: Mapping[Op, T], memo: Mapping[Op, Op]) -> dict[Op, T]:
    out = dict(table)
    for old, new in memo.items():
        if old in table and new not in out:
            out[new] = table[old]
    return out
