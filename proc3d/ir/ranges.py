"""Inputs computed outside a node's range, treated as Blender treats them: one rule for every path.

A literal outside an input's [min, max] is an error (PCG032). A value *computed* outside it (from a
parameter: `cylinder(vertices=n - 10)`) is what Blender meets when a slider moves, and Blender does
not fail: per input, it makes nothing, clamps, passes the geometry through or computes with the value
as it is (the input's `below` / `above` policy in the node table, measured on Blender 4.2 and 5.0).
The reference evaluator (live edits), the `ranges` pass (baked targets) and the check at the
default values all call `settle` here, so they agree, and each reports it as a warning (PCG110) at
the node's line.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from proc3d import literals
from proc3d.diagnostics import Diagnostic, Span
from proc3d.ir.schema import In, NodeDef, Policy
from proc3d.ir.types import FLOAT, INT, VECTOR

CODE = "PCG110"


@dataclass(frozen=True)
class Settled:
    """What the node does with its operand values: compute (with `values`), or not."""

    policy: Policy  # the strongest policy that applied: empty > unchanged > clamp > raw
    values: tuple[object, ...]  # the operands to compute with (clamped where the policy clamps)
    outside: tuple[tuple[In, object, Policy], ...]  # each input found outside, its value and policy


_STRENGTH = {"raw": 0, "clamp": 1, "unchanged": 2, "empty": 3}

# What a node does past a bound, in a few words (docs/nodes.md, PCG103).
EFFECT: dict[str, str] = {
    "empty": "the node makes nothing",
    "clamp": "Blender uses the bound",
    "unchanged": "the node leaves its geometry unchanged",
    "raw": "Blender uses the value as it is",
}


def ranged_inputs(node: NodeDef, attrs: Mapping[str, object]) -> tuple[int, ...]:
    """The positions of the node's number inputs that have a range (the only ones `settle` looks
    at), leaving out those its options hide: Blender ignores a cylinder's fill_segments when it has
    no caps, whatever their value."""
    hidden = {inp for opt, values, inp in (node.blender.hidden if node.blender else ()) if attrs.get(opt) in values}
    return tuple(
        i
        for i, inp in enumerate(node.inputs)
        if inp.type in (FLOAT, INT, VECTOR)
        and (inp.min is not None or inp.max is not None)
        and inp.name not in hidden
        and not inp.field  # a value per element: its kernel settles each one
    )


def settle(node: NodeDef, values: Sequence[object], positions: Sequence[int]) -> Settled | None:
    """None when every ranged operand is inside its range (the common case, kept cheap)."""
    found: list[tuple[In, object, Policy]] = []
    fixed = list(values)
    policy: Policy = "raw"
    for i in positions:
        inp, v = node.inputs[i], values[i]
        below, above = _outside(v, inp)
        if not (below or above):
            continue
        p = inp.below if below else inp.above
        found.append((inp, v, p))
        if p == "clamp":
            fixed[i] = _clamp(v, inp)
        if _STRENGTH[p] > _STRENGTH[policy]:
            policy = p
    if not found:
        return None
    return Settled(policy, tuple(fixed), tuple(found))


def _outside(v: object, inp: In) -> tuple[bool, bool]:
    items = v if isinstance(v, tuple) else (v,)
    below = inp.min is not None and any(x < inp.min for x in items)
    above = inp.max is not None and any(x > inp.max for x in items)
    return below, above


def _clamp(v: object, inp: In) -> object:
    def one(x: float) -> float:
        if inp.min is not None and x < inp.min:
            return type(x)(inp.min)
        if inp.max is not None and x > inp.max:
            return type(x)(inp.max)
        return x

    return tuple(one(x) for x in v) if isinstance(v, tuple) else one(v)  # type: ignore[arg-type]


def warnings(node: NodeDef, settled: Settled, span: Span | None) -> list[Diagnostic]:
    name = node.overload or node.name
    out = []
    for inp, v, policy in settled.outside:
        below = _outside(v, inp)[0]
        bound = inp.min if below else inp.max
        limit = literals.message(bound)
        side = f"below its minimum {limit}" if below else f"above its maximum {limit}"
        effect = {
            "empty": f"the {name} is empty, as in Blender",
            "clamp": f"Blender uses {literals.message(_clamp(v, inp))}",
            "unchanged": f"the {name} leaves its input unchanged, as in Blender",
            "raw": "Blender computes with it as it is",
        }[policy]
        out.append(
            Diagnostic(
                CODE,
                f"{name}: {inp.name} = {literals.message(v)} is {side}; {effect}",
                span,
                f"keep the expression that computes {inp.name} at {limit} or "
                + ("more" if below else "less")
                + " for every parameter value (narrow the parameters' ranges, or clamp it)",
                severity="warning",
            )
        )
    return out
