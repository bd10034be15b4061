"""Value types of the IR: Float, Int, Bool, Vector and Geometry, and the field form of each scalar.

A field type (`float field`) is a value with one element per item of the geometry the consuming
node evaluates it on (docs/language.md, "Fields"). It has no domain: the consuming node's is used.

Geometry carries the set of components it may hold (mesh, curve, points, instances) and, for
instances, the components of what they instance. That is enough to reject `fill(cube())` (fill needs a
curve) while still letting `join` mix kinds, as Blender does.
"""

from __future__ import annotations

from dataclasses import dataclass

KINDS = ("mesh", "curve", "points", "instances")


@dataclass(frozen=True)
class ScalarType:
    name: str  # float, int, bool, vector
    field: bool = False  # one value per element of the consuming node's geometry

    def __str__(self) -> str:
        return f"{self.name} field" if self.field else self.name


FLOAT = ScalarType("float")
INT = ScalarType("int")
BOOL = ScalarType("bool")
VECTOR = ScalarType("vector")
SCALARS = {t.name: t for t in (FLOAT, INT, BOOL, VECTOR)}
ANY = ScalarType("any")  # only in node signatures: an input that takes a value of any type (switch)
FIELDS = {f"{t.name} field": ScalarType(t.name, True) for t in SCALARS.values()}


def field_of(t: ScalarType) -> ScalarType:
    """The field type of a scalar type: `float` -> `float field`."""
    return t if t.field else FIELDS[f"{t.name} field"]


def single(t: Type) -> Type:
    """The single-value type of a field type (and every other type as it is)."""
    return SCALARS[t.name] if isinstance(t, ScalarType) and t.field else t


def is_field(t: Type) -> bool:
    return isinstance(t, ScalarType) and t.field


@dataclass(frozen=True)
class GeometryType:
    kinds: frozenset[str]
    inner: frozenset[str] = frozenset()  # components inside instances, when "instances" is a kind

    def __str__(self) -> str:
        if self.kinds == frozenset(KINDS) and not self.inner:
            return "geometry"
        if not self.kinds:
            return "empty"
        parts = []
        for k in KINDS:
            if k not in self.kinds:
                continue
            if k == "instances" and self.inner:
                parts.append("instances<" + "|".join(i for i in KINDS if i in self.inner) + ">")
            else:
                parts.append(k)
        return "|".join(parts)

    def has(self, kind: str) -> bool:
        return kind in self.kinds

    def union(self, other: GeometryType) -> GeometryType:
        return GeometryType(self.kinds | other.kinds, self.inner | other.inner)

    def realized(self) -> GeometryType:
        """What Realize Instances leaves: every instance turned into its own components."""
        if "instances" not in self.kinds:
            return self
        inner = self.inner or frozenset(KINDS) - {"instances"}
        return GeometryType((self.kinds - {"instances"}) | inner)


def geo(*kinds: str) -> GeometryType:
    return GeometryType(frozenset(kinds))


MESH = geo("mesh")
CURVE = geo("curve")
POINTS = geo("points")
GEOMETRY = geo(*KINDS)
EMPTY = geo()

Type = ScalarType | GeometryType


def assignable(actual: Type, expected: Type) -> bool:
    """Can a value of `actual` feed an input of `expected` without an explicit conversion?

    Int widens to Float, as Blender's sockets do. A single value fits a field input (it is the same
    for every element); a field never fits where one value is needed. A geometry input accepts any
    geometry that may hold a component it works on (the others pass through or are ignored, as in
    Blender)."""
    if expected == ANY:
        return True
    if is_field(actual) and not is_field(expected):
        return False  # one value per element is not one value
    actual, expected = single(actual), single(expected)  # a single value is the same for every element
    if isinstance(expected, GeometryType):
        return isinstance(actual, GeometryType) and (
            expected == GEOMETRY or bool(actual.kinds & expected.kinds) or not actual.kinds
        )
    if actual == expected:
        return True
    return actual == INT and expected == FLOAT


def parse_type(text: str) -> Type | None:
    """Inverse of str(type), for the IR text format."""
    if text in SCALARS:
        return SCALARS[text]
    if text in FIELDS:
        return FIELDS[text]
    if text == "geometry":
        return GEOMETRY
    if text == "empty":
        return EMPTY
    kinds: set[str] = set()
    inner: set[str] = set()
    for part in split_top_level(text, "|", "<>"):
        if part.startswith("instances<") and part.endswith(">"):
            kinds.add("instances")
            inner.update(part[len("instances<") : -1].split("|"))
        elif part in KINDS:
            kinds.add(part)
        else:
            return None
    if not inner <= set(KINDS):
        return None
    return GeometryType(frozenset(kinds), frozenset(inner))


def split_top_level(text: str, sep: str, brackets: str) -> list[str]:
    """Split on `sep` where it is outside the bracket pair `brackets` ("<>", "()")."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        depth += {brackets[0]: 1, brackets[1]: -1}.get(ch, 0)
        if ch == sep and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    return parts
