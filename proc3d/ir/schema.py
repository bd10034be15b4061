"""The shape of a node-table entry. The entries themselves are in `table.py`."""

from __future__ import annotations

from collections import namedtuple
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any, Literal, Protocol, cast

from proc3d.ir.core import Op
from proc3d.ir.types import GeometryType, ScalarType, Type

if TYPE_CHECKING:
    from proc3d.ir.core import AttrValue, Value

# Given the operand types and options, the result type, or a message saying why the operands are wrong.
ResultRule = Callable[[Sequence[Type], Mapping[str, "AttrValue"]], "Type | str"]


# Builds an op for a table node: (name, operands) -> op (proc3d.ir.build.node). Lowerings are given
# it, so the table never imports the builder that reads the table.
class Build(Protocol):
    def __call__(self, name: str, operands: Sequence[Op], attrs: Mapping[str, AttrValue] | None = None, /) -> Op: ...


# A lowering builds the node out of core nodes: (build, operands, options) -> op.
Lowering = Callable[[Build, Sequence["Op"], Mapping[str, "AttrValue"]], "Op"]
Fold = Callable[..., "Value"]


# What a node does with a value computed at run time outside its input's [min, max], as Blender
# does (measured on Blender 4.2 and 5.0 for every ranged input): the node makes nothing ("empty",
# with Blender's "Vertices must be at least 3"), uses the nearest bound ("clamp"), passes its
# geometry through untouched ("unchanged": a fillet with no segments), or computes with the value
# as it is ("raw": a negative radius mirrors the shape). A literal outside the range is an error.
Policy = Literal["empty", "clamp", "unchanged", "raw"]


@dataclass(frozen=True)
class In:
    """A value input (a socket). `default=None` means the input is required."""

    name: str
    type: Type
    default: Value | None = None
    min: float | None = None
    max: float | None = None
    socket: str | int | None = None  # Blender input socket: name, identifier or index
    angle: bool = False  # written in degrees in PCG, radians in the IR and Blender
    doc: str = ""
    optional_geometry: bool = False  # a geometry input that may be left unconnected
    below: Policy = "raw"  # a computed value under `min` (see Policy)
    above: Policy = "raw"  # a computed value over `max`
    # Evaluated per element of the node's geometry (a diamond socket in Blender): it takes a field.
    # Every input of a node that makes a value (math, compare) takes one: `build.misplaced_fields`.
    field: bool = False
    # The field input (`index`) a left-out input stands for, as Blender's implicit inputs: Random
    # Value's ID is the index unless given.
    implicit: str | None = None

    @property
    def required(self) -> bool:
        return self.default is None and not self.optional_geometry and self.implicit is None


@dataclass(frozen=True)
class Opt:
    """A compile-time option (a Blender node property): one of a fixed set of literal choices."""

    name: str
    choices: tuple[str, ...] | tuple[bool, ...]
    default: str | bool
    prop: str | None = None  # Blender property the option sets
    blender: tuple[str, ...] | tuple[bool, ...] = ()  # Blender's value for each choice (same order)
    doc: str = ""
    # Blender 5.0 turned some properties into menu sockets, set by display name: (socket, names).
    menu: tuple[str, tuple[str, ...]] | None = None

    def blender_value(self, choice: str | bool) -> str | bool:
        values = self.blender or self.choices
        return values[list(self.choices).index(choice)]

    def menu_label(self, choice: str | bool) -> str | None:
        return self.menu[1][list(self.choices).index(choice)] if self.menu else None


@dataclass(frozen=True)
class Blender:
    """How a node maps onto one Blender Geometry Nodes node."""

    idname: str
    output: str | int = 0
    props: tuple[tuple[str, str | bool], ...] = ()  # fixed node properties (operation, mode, data_type)
    fixed: tuple[tuple[str | int, Value], ...] = ()  # hidden input sockets set to a fixed value
    output_from: str | None = None  # the output socket is named by this option's Blender value
    # Fixed properties that Blender 5.0 shows as menu sockets: (property, socket, display name).
    menus: tuple[tuple[str, str, str], ...] = ()
    # Inputs that link elsewhere for some option values: (option, values, input, socket). Mesh
    # Boolean's union and intersect take every operand in its multi-input "Mesh 2".
    reroute: tuple[tuple[str, tuple[str, ...], str, str], ...] = ()
    # Inputs Blender hides for some option values: (option, values, input). Their values are not
    # set (Infinigen's NodeWrangler refuses a hidden socket).
    hidden: tuple[tuple[str, tuple[str, ...], str], ...] = ()


@dataclass(frozen=True)
class Alias:
    """Another PCG name for a node, optionally presetting options (`union` = boolean, union)."""

    name: str
    preset: tuple[tuple[str, str | bool], ...] = ()


# An operand that is the empty geometry (the `empty` op), where a trait names an operand value.
EMPTY_GEOMETRY: Literal["empty"] = "empty"


@dataclass(frozen=True)
class Traits:
    """Algebraic facts about a node. The fold pass derives its rewrite rules from them
    (`proc3d.ir.passes.fold`), so a new node states them here and nowhere else."""

    commutative: bool = False  # f(a, b) == f(b, a): the rules hold with the two operands swapped
    # (input, value): this input at this value gives back the other operand (a + 0 is a).
    identity: tuple[str, Value | Literal["empty"]] | None = None
    # (input, value, result): this input at this value makes the result that constant (a and false).
    absorbs: tuple[str, Value, Value] | None = None
    involution: bool = False  # f(f(x)) is x
    identity_at_defaults: bool = False  # every input but the first at its default gives back the first
    empty_if: tuple[str, ...] = ()  # an empty geometry in any of these inputs makes the result empty
    when: tuple[str, str | bool] | None = None  # (option, choice): these facts hold only for that choice


class Bound(Protocol):
    """A node's operands by input name (`NodeDef.bind`)."""

    def __getattr__(self, name: str, /) -> Any: ...


@dataclass(frozen=True)
class NodeDef:
    name: str
    category: str
    doc: str
    inputs: tuple[In, ...]
    result: Type | ResultRule
    result_doc: str = ""
    options: tuple[Opt, ...] = ()
    aliases: tuple[Alias, ...] = ()
    overload: str | None = None  # the PCG function this node implements for its operand types
    blender: Blender | None = None
    fold: Fold | None = None  # pure function of constant operand values (in input order)
    lowering: Lowering | None = None  # for nodes with no single Blender node
    traits: tuple[Traits, ...] = ()  # algebraic facts, for the fold pass
    variadic: bool = False  # the single input repeats: join(a, b, c, …)
    int_closed: bool = False  # all-Int operands give an Int result (math on counts)
    examples: tuple[str, ...] = field(default=())

    def input(self, name: str) -> In | None:
        return next((i for i in self.inputs if i.name == name), None)

    def bind(self, operands: Op | Sequence[Any]) -> Bound:
        """The operands (of an op, or values in input order) by input name: `bind(op).radius`.

        Backends and kernels read operands through this, never by position, so reordering a
        node's inputs in its entry cannot silently swap them. A variadic node's one input holds
        every operand (`bind(op).geometry` of a join is a tuple)."""
        items = operands.operands if isinstance(operands, Op) else operands
        if self.variadic:
            return cast(Bound, self._bound((tuple(items),)))
        return cast(Bound, self._bound(items))

    @cached_property
    def _bound(self) -> Callable[[Sequence[Any]], tuple[Any, ...]]:
        # One named-tuple class per entry: attribute access as fast as a tuple index.
        cls = namedtuple(f"{self.name.replace('.', '_')}_inputs", [i.name for i in self.inputs])  # type: ignore[misc]
        return cls._make

    def option(self, name: str) -> Opt | None:
        return next((o for o in self.options if o.name == name), None)

    def result_type(self, operand_types: Sequence[Type], attrs: Mapping[str, AttrValue]) -> Type | str:
        if isinstance(self.result, ScalarType | GeometryType):
            return self.result
        return self.result(operand_types, attrs)

    @property
    def pcg_names(self) -> tuple[str, ...]:
        names = [self.overload] if self.overload else []
        return (self.name, *names, *(a.name for a in self.aliases))


@dataclass(frozen=True)
class Sugar:
    """A surface shorthand that expands to a node with other arguments (T, R, S → transform).

    Its numbers (x, y, z) fill one vector input of that node, `into`, as if given by name there:
    that input's own traits apply (an `angle` input takes degrees), the other inputs keep their
    defaults."""

    name: str
    doc: str
    inputs: tuple[In, ...]
    expands_to: str
    into: str  # the input of `expands_to` that (x, y, z) fill
    verb: str  # what it does, for hints: "to move by a vector use transform(g, translation=v)"
    uniform: bool = False  # one number is all three axes: S(g, s)
    options: tuple[Opt, ...] = ()
