"""The IR text format: prints a Program and parses it back to the same (hash-consed) ops.

    pcg-ir 1
    program table
    param @leg_height : float = 1.5 range=[0.2, 4.0] label="Leg height" group="legs"
    %0 = math.multiply(@leg_height, -0.5) : float
    %legs = transform(%3, %1, (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)) : instances<mesh>
    %5 = cylinder(@leg_radius, @leg_height, 32, 1, 1) {fill="ngon"} : mesh
    out %9

Operands are `%name` (an op line above), `@param`, `empty`, or an inline constant. Ops that carry a
PCG name print under it (`%legs`); the others are numbered. Every op prints its operands in the node
table's input order, defaults included, so nothing is implied.
"""

from __future__ import annotations

import json
import re

from proc3d.diagnostics import Diagnostics, PCGError, Source, Span, source_lines
from proc3d.ir.core import AttrValue, Op, ParamSpec, Program, Value, const, empty, format_value, param
from proc3d.ir.types import BOOL, FLOAT, INT, VECTOR, ScalarType, Type, parse_type, split_top_level

HEADER = "pcg-ir 1"


def _inline(op: Op) -> bool:
    return op.name in ("const", "param", "empty")


def _fmt_attr(v: AttrValue) -> str:
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    return format_value(v)


def print_program(program: Program) -> str:
    lines = [HEADER, f"program {program.name}"]
    for p in program.params:
        parts = [f"param @{p.name} : {p.type} = {format_value(p.default)}"]
        if p.min is not None and p.max is not None:
            parts.append(f"range=[{format_value(p.min)}, {format_value(p.max)}]")
        if p.label:
            parts.append(f"label={json.dumps(p.label, ensure_ascii=False)}")
        if p.description:
            parts.append(f"description={json.dumps(p.description, ensure_ascii=False)}")
        if p.group:
            parts.append(f"group={json.dumps(p.group, ensure_ascii=False)}")
        lines.append(" ".join(parts))
    ids: dict[Op, str] = {}
    used_names: set[str] = set()
    counter = 0
    for op in program.body:
        if _inline(op):
            continue
        name = program.names.get(op)
        if name is None or name in used_names:
            name = str(counter)
            counter += 1
        used_names.add(name)
        ids[op] = "%" + name
        operands = ", ".join(_ref(o, ids) for o in op.operands)
        attrs = "".join([" {" + ", ".join(f"{k}={_fmt_attr(v)}" for k, v in op.attrs) + "}"] if op.attrs else [])
        lines.append(f"{ids[op]} = {op.name}({operands}){attrs} : {op.type}")
    lines.append(f"out {_ref(program.output, ids)}")
    return "\n".join(lines) + "\n"


def _ref(op: Op, ids: dict[Op, str]) -> str:
    if op.name == "const":
        return format_value(op.value)
    if op.name == "param":
        return f"@{op.attr('name')}"
    if op.name == "empty":
        return "empty"
    return ids[op]


# ── parsing ──────────────────────────────────────────────────────────────────────────────────

_NUM = r"-?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|inf|nan)"
_TOKEN = re.compile(
    rf"""\s*(?:
      (?P<vec>\(\s*{_NUM}\s*,\s*{_NUM}\s*,\s*{_NUM}\s*\))
    | (?P<num>{_NUM})
    | (?P<ref>%[A-Za-z0-9_]+)
    | (?P<param>@[A-Za-z_][A-Za-z0-9_]*)
    | (?P<word>true|false|empty)
    )\s*""",
    re.X,
)
_OP_LINE = re.compile(
    r"^%(?P<id>[A-Za-z0-9_]+) = (?P<name>[a-z_][a-z_.0-9]*)\((?P<args>.*?)\)(?P<attrs> \{.*\})?"
    r" : (?P<type>\S+(?: field)?)$"
)
_PARAM_LINE = re.compile(r"^param @(?P<name>[A-Za-z_][A-Za-z0-9_]*) : (?P<type>\w+) = (?P<rest>.*)$")


class _Reader:
    def __init__(self, text: str, filename: str) -> None:
        self.source = Source(text, filename)
        self.diags = Diagnostics(self.source)

    def fail(self, line: int, message: str, hint: str | None = None) -> PCGError:
        text = self.source.line_text(line)
        self.diags.error("PCG060", message, Span(line, 1, line, len(text) + 1), hint)
        return PCGError(self.diags.sorted(), self.source)

    def value(self, text: str, line: int) -> Value:
        m = _TOKEN.fullmatch(text)
        if not m or not (m["vec"] or m["num"] or m["word"] in ("true", "false")):
            raise self.fail(line, f"expected a constant, got '{text}'")
        if m["vec"]:
            return tuple(float(x) for x in re.findall(_NUM, m["vec"]))  # type: ignore[return-value]
        if m["num"]:
            s = m["num"]
            return float(s) if re.search(r"[.eEn]", s) else int(s)
        return m["word"] == "true"


def parse_program(text: str, filename: str = "<ir>") -> Program:
    r = _Reader(text, filename)
    lines = source_lines(text)  # as Source.line_text counts them for the diagnostics
    if not lines or lines[0].strip() != HEADER:
        raise r.fail(1, f"IR text must start with '{HEADER}'")
    name = "program"
    params: list[ParamSpec] = []
    env: dict[str, Op] = {}
    names: dict[Op, str] = {}
    body: dict[Op, None] = {}
    spans: dict[Op, Span] = {}
    output: Op | None = None
    for no, raw in enumerate(lines[1:], start=2):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith("program "):
            name = line.split(" ", 1)[1].strip()
        elif line.startswith("param "):
            params.append(_param_line(r, line, no))
        elif line.startswith("out "):
            output = _operand(r, line[4:].strip(), env, params, no)
        elif (m := _OP_LINE.match(line)) is not None:
            operands = [_operand(r, a.strip(), env, params, no) for a in _split_args(m["args"])]
            attrs = _attrs(r, m["attrs"], no)
            t = parse_type(m["type"])
            if t is None:
                raise r.fail(no, f"unknown type '{m['type']}'")
            op = Op.make(m["name"], operands, attrs, t)
            env["%" + m["id"]] = op
            if not m["id"].isdigit():
                names.setdefault(op, m["id"])
            body[op] = None
            spans.setdefault(op, Span(no, 1, no, len(raw) + 1))
        else:
            raise r.fail(no, "cannot read this line", "lines are `param …`, `%x = op(…) : type` or `out %x`")
    if output is None:
        raise r.fail(len(lines), "missing `out` line")
    param_ops = [param(p.name, p.type) for p in params]
    full_body = tuple(dict.fromkeys([*param_ops, *_with_operands(body)]))
    return Program(name, tuple(params), full_body, output, names, spans, r.source)


def _with_operands(body: dict[Op, None]) -> list[Op]:
    out: list[Op] = []
    for op in body:
        out.extend(o for o in op.operands if o.name in ("const", "empty"))
        out.append(op)
    return out


def _split_args(text: str) -> list[str]:
    return [p for p in split_top_level(text, ",", "()") if p.strip()]


def _operand(r: _Reader, text: str, env: dict[str, Op], params: list[ParamSpec], line: int) -> Op:
    if text.startswith("%"):
        if text not in env:
            raise r.fail(line, f"'{text}' is not defined above")
        return env[text]
    if text.startswith("@"):
        spec = next((p for p in params if p.name == text[1:]), None)
        if spec is None:
            raise r.fail(line, f"parameter '{text}' is not declared")
        return param(spec.name, spec.type)
    if text == "empty":
        return empty()
    return const(r.value(text, line))


def _attrs(r: _Reader, text: str | None, line: int) -> dict[str, AttrValue]:
    if not text:
        return {}
    out: dict[str, AttrValue] = {}
    body = text.strip()[1:-1]
    for m in re.finditer(r'\s*([a-z_]+)=("(?:[^"\\]|\\.)*"|true|false)\s*,?', body):
        key, raw = m.group(1), m.group(2)
        out[key] = json.loads(raw) if raw.startswith('"') else raw == "true"
    return out


def _param_line(r: _Reader, line: str, no: int) -> ParamSpec:
    m = _PARAM_LINE.match(line)
    if m is None:
        raise r.fail(no, "cannot read this parameter", "param @name : type = default [key=value …]")
    t = parse_type(m["type"])
    if not isinstance(t, ScalarType) or t not in (FLOAT, INT, BOOL, VECTOR):
        raise r.fail(no, f"a parameter cannot be of type {m['type']}")
    rest = m["rest"]
    dm = re.match(r"(\([^)]*\)|\S+)", rest)
    assert dm is not None
    default = r.value(dm.group(1), no)
    fields = dict(
        (k, json.loads(v) if v.startswith('"') else v)
        for k, v in re.findall(r'(\w+)=("(?:[^"\\]|\\.)*"|\[[^\]]*\])', rest[dm.end() :])
    )
    lo = hi = None
    if "range" in fields:
        bounds = [r.value(x.strip(), no) for x in str(fields["range"]).strip("[]").split(",")]
        if len(bounds) != 2 or not all(isinstance(b, int | float) and not isinstance(b, bool) for b in bounds):
            raise r.fail(no, "a range is [min, max] with two numbers")
        lo, hi = bounds
    value = const(default, t).value
    return ParamSpec(
        m["name"],
        t,
        value,
        lo,  # type: ignore[arg-type]
        hi,  # type: ignore[arg-type]
        str(fields.get("label", "")),
        fields.get("description"),
        fields.get("group"),
    )


__all__ = ["HEADER", "Type", "parse_program", "print_program"]
