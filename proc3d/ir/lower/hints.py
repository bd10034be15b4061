"""The help lines of a call that does not bind: a known mistake's fix, the closest real name, or
the signature to follow."""

from __future__ import annotations

from proc3d.diagnostics import did_you_mean
from proc3d.ir import mistakes, table
from proc3d.ir.core import format_option, format_value
from proc3d.ir.schema import In, Opt


def kind_hint(need: str, got: str) -> str:
    if need == "curve" and "mesh" in got:
        return "start from a curve: rectangle, curve_circle or curve_line"
    if need == "mesh" and "curve" in got:
        return "make a mesh first: fill(curve) or curve_to_mesh(curve, profile)"
    if need == "mesh" and "instances" in got:
        return "realize the instances first: realize(…)"
    return f"pass a {need}"


def pcg_name(fname: str) -> str:
    """The PCG name of a called function: an alias (box, sphere) gives its node's name."""
    nodes = table.FUNCTIONS.get(fname)
    return (nodes[0].overload or nodes[0].name) if nodes else fname


def argument_hint(fname: str, name: str, inputs: tuple[In, ...], options: tuple[Opt, ...]) -> str:
    """For an unknown keyword: a known mistake's fix, else the closest real name, else the signature."""
    names = [i.name for i in inputs] + [o.name for o in options]
    return (
        mistakes.argument_hint(pcg_name(fname), name, fname)
        or did_you_mean(name, names)
        or signature_hint(fname, inputs, options)
    )


def signature_hint(fname: str, inputs: tuple[In, ...], options: tuple[Opt, ...]) -> str:
    parts = [i.name if i.required else f"{i.name}={_show_default(i)}" for i in inputs]
    parts += [f"{o.name}={format_option(o.default)}" for o in options]
    return f"{fname}({', '.join(parts)})"


def _show_default(i: In) -> str:
    if i.optional_geometry and i.default is None:
        return "nothing"
    if i.implicit is not None and i.default is None:  # a left-out ID is each element's index
        return i.implicit
    assert i.default is not None
    return format_value(i.default)
