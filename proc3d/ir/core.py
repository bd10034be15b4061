"""The IR: a typed SSA graph of frozen, hash-consed ops.

An `Op` is created only through `Op.make`, which returns the existing op when one with the same name,
operands, attributes and type already exists. Two equal computations are therefore the same object:
common-subexpression elimination is free, and ops compare with `is`. (The idea is tinygrad's UOp.)

Three ops are built in rather than in the node table: `const` (a literal value), `param` (an exposed
parameter, read from `Program.params`) and `empty` (geometry with nothing in it).
"""

from __future__ import annotations

import dataclasses
import weakref
from collections.abc import Container, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from proc3d.diagnostics import Diagnostic, Source, Span
from proc3d.ir.types import BOOL, EMPTY, FLOAT, INT, VECTOR, ScalarType, Type
from proc3d.literals import pcg as format_value  # a value's PCG text, here for its many callers

AttrValue = str | bool | int | float | tuple[float, float, float]
Value = bool | int | float | tuple[float, float, float]
BUILTINS = ("const", "param", "empty")


def _key_of(v: object) -> object:
    # 1 == 1.0 == True and 0.0 == -0.0 in Python; constants must stay apart, so key on type and repr.
    if isinstance(v, tuple):
        return tuple(_key_of(x) for x in v)
    return (type(v).__name__, repr(v))


class Op:
    __slots__ = ("__weakref__", "attrs", "name", "operands", "type")
    _interned: ClassVar[weakref.WeakValueDictionary[object, Op]] = weakref.WeakValueDictionary()

    name: str
    operands: tuple[Op, ...]
    attrs: tuple[tuple[str, AttrValue], ...]
    type: Type

    @classmethod
    def make(
        cls,
        name: str,
        operands: Iterable[Op] = (),
        attrs: Mapping[str, AttrValue] | None = None,
        type: Type = FLOAT,
    ) -> Op:
        ops = tuple(operands)
        items = tuple(sorted((attrs or {}).items()))
        key = (name, ops, tuple((k, _key_of(v)) for k, v in items), type)
        found = cls._interned.get(key)
        if found is not None:
            return found
        op = object.__new__(cls)
        object.__setattr__(op, "name", name)
        object.__setattr__(op, "operands", ops)
        object.__setattr__(op, "attrs", items)
        object.__setattr__(op, "type", type)
        cls._interned[key] = op
        return op

    def __setattr__(self, key: str, value: object) -> None:
        raise AttributeError("Op is immutable")

    def attr(self, key: str, default: Any = None) -> Any:
        for k, v in self.attrs:
            if k == key:
                return v
        return default

    @property
    def is_const(self) -> bool:
        return self.name == "const"

    @property
    def value(self) -> Value:
        assert self.name == "const", self
        return self.attr("value")  # type: ignore[no-any-return]

    def replace(self, operands: tuple[Op, ...] | None = None, type: Type | None = None) -> Op:
        return Op.make(
            self.name,
            self.operands if operands is None else operands,
            dict(self.attrs),
            self.type if type is None else type,
        )

    def __repr__(self) -> str:
        inner = ", ".join([*(o.name for o in self.operands), *(f"{k}={v!r}" for k, v in self.attrs)])
        return f"Op({self.name}({inner}) : {self.type})"


# ── constructors for the built-in ops ─────────────────────────────────────────────────────────


def const(value: Value, type: ScalarType | None = None) -> Op:
    """A constant, normalised to its type: Int widens to Float, a scalar broadcasts to a Vector."""
    t = type or type_of_value(value)
    return Op.make("const", (), {"value": coerce_value(value, t)}, t)


def empty() -> Op:
    return Op.make("empty", (), {}, EMPTY)


def param(name: str, type: ScalarType) -> Op:
    return Op.make("param", (), {"name": name}, type)


def type_of_value(value: object) -> ScalarType:
    if isinstance(value, bool):
        return BOOL
    if isinstance(value, int):
        return INT
    if isinstance(value, float):
        return FLOAT
    if isinstance(value, tuple) and len(value) == 3:
        return VECTOR
    raise TypeError(f"not a PCG value: {value!r}")


def coerce_value(value: Value, t: ScalarType) -> Value:
    if t == FLOAT:
        assert not isinstance(value, tuple | bool)
        return float(value)
    if t == INT:
        assert isinstance(value, int) and not isinstance(value, bool)
        return value
    if t == BOOL:
        return bool(value)
    if isinstance(value, tuple):
        return (float(value[0]), float(value[1]), float(value[2]))
    assert not isinstance(value, bool)
    v = float(value)
    return (v, v, v)


def format_option(choice: str | bool) -> str:
    """An option's value as PCG writes it: `true`, `false`, or a string in double quotes."""
    return format_value(choice) if isinstance(choice, bool) else f'"{choice}"'


# ── the program ──────────────────────────────────────────────────────────────────────────────


@dataclass(frozen=True)
class ParamSpec:
    """One exposed parameter: the contract every UI reads (`pcgc params`)."""

    name: str
    type: ScalarType
    default: Value
    min: float | int | None = None
    max: float | int | None = None
    label: str = ""
    description: str | None = None
    group: str | None = None
    span: Span | None = field(default=None, compare=False)

    @property
    def display_label(self) -> str:
        return self.label or self.name.replace("_", " ").strip().capitalize()

    def to_dict(self) -> dict[str, object]:
        default: object = list(self.default) if isinstance(self.default, tuple) else self.default
        return {
            "name": self.name,
            "type": str(self.type),
            "default": default,
            "min": self.min,
            "max": self.max,
            "label": self.display_label,
            "description": self.description,
            "group": self.group,
            "widget": {"float": "slider", "int": "slider", "bool": "checkbox", "vector": "vector"}[self.type.name],
        }


@dataclass(frozen=True, eq=False)
class Program:
    name: str
    params: tuple[ParamSpec, ...]
    body: tuple[Op, ...]  # every op once, operands before users
    output: Op
    names: Mapping[Op, str] = field(default_factory=dict)  # the PCG name bound to an op (its part name)
    spans: Mapping[Op, Span] = field(default_factory=dict)  # where an op was written, for diagnostics
    source: Source | None = None
    warnings: tuple[Diagnostic, ...] = ()
    # Each parameter that specialize bound (or, for parametric targets, moved), as it was declared,
    # with its new value: targets use it for metadata (glTF extras, USD customData).
    baked: tuple[tuple[ParamSpec, Value], ...] = ()

    def param(self, name: str) -> ParamSpec | None:
        return next((p for p in self.params if p.name == name), None)

    def with_(self, **changes: Any) -> Program:
        return dataclasses.replace(self, **changes)

    def live(self) -> tuple[Op, ...]:
        """The ops the output depends on, in body order."""
        return tuple(toposort([self.output]))


def toposort(roots: Iterable[Op], known: Container[Op] = ()) -> Iterator[Op]:
    """Operands before users, each op once, in a deterministic order. Iterative: graphs can be deep.

    Ops in `known` (and everything below them) are taken as already emitted and not walked again."""
    seen: set[Op] = set()
    for root in roots:
        if root in seen or root in known:
            continue
        stack: list[tuple[Op, int]] = [(root, 0)]
        while stack:
            op, i = stack.pop()
            if i < len(op.operands):
                stack.append((op, i + 1))
                child = op.operands[i]
                if child not in seen and child not in known:
                    stack.append((child, 0))
            elif op not in seen:
                seen.add(op)
                yield op


__all__ = [
    "BUILTINS",
    "FLOAT",
    "INT",
    "Op",
    "ParamSpec",
    "Program",
    "const",
    "empty",
    "format_value",
    "param",
    "toposort",
]
