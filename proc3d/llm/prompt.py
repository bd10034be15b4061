"""The prompt: a system prompt generated from the node table, retrieved examples, the instruction.

The function reference in the system prompt is printed from the table entries themselves (inputs,
defaults, options, result kind, the first sentence of the doc), so it cannot drift from the
language. Examples are earlier turns of the chat: the user asks, the assistant answers with the
program alone.
"""

from __future__ import annotations

from collections.abc import Sequence

from proc3d.ir import table
from proc3d.ir.core import format_value
from proc3d.ir.schema import In, NodeDef
from proc3d.llm.store import Example

Message = dict[str, str]

INTRO = """\
You write PCG (Procedural Compact Graph), a small language for parametric 3D shapes with the \
semantics of Blender Geometry Nodes. One statement per line:
- `in name = default [min, max] "Label" @group` declares a parameter: a number is a slider, true/false a checkbox.
- `name = expression` defines a part or a value; use only names defined above.
- `out expression` ends the program with the geometry to show; it is the last line.
Units are metres and degrees; Z is up and shapes stand on z = 0. Arguments go by position, then by \
name (`cylinder(radius=r, depth=h)`). `a |> f(x)` means f(a, x). Arithmetic: + - * / % **, \
comparisons, and, or, not; `v.x` is a vector's component.
Answer with the program only: no explanations, no code fences."""


def _arg(i: In) -> str:
    if i.implicit is not None:
        return f"{i.name}={i.implicit}"
    each = "*" if i.field else ""  # takes a field: a value per element
    if i.required:
        return i.name + each
    if i.default is None:
        return f"{i.name}=nothing"
    return f"{i.name}{each}={format_value(i.default)}"


def _choices(choices: tuple[str, ...] | tuple[bool, ...]) -> str:
    if all(isinstance(c, bool) for c in choices):
        return "|".join("true" if c else "false" for c in choices)
    return '"' + "|".join(map(str, choices)) + '"'


def _signature(name: str, node: NodeDef) -> str:
    args = [_arg(i) for i in node.inputs]
    if node.variadic:
        args = [f"{node.inputs[0].name}, …"]
    preset = table.resolve_alias(name, node)
    args += [f"{o.name}={_choices(o.choices)}" for o in node.options if o.name not in preset]
    result = node.result if not callable(node.result) else node.result_doc or "geometry"
    doc = node.doc.split(". ")[0].rstrip(".")
    return f"{name}({', '.join(args)}) -> {result}: {doc}"


def function_reference() -> str:
    """One line per geometry and value node, then the shorthands and the math functions."""
    lines = []
    nodes = (*table.GEOMETRY_NODES, *table.FIELD_NODES, *table.LOWERED_NODES, *table.VALUE_NODES)
    for node in (*nodes, *table.ROTATION_NODES, *table.RANDOM_NODES):
        if "." in node.name:
            continue
        lines.append(_signature(node.name, node))
    lines += [s.doc.replace("`", "") for s in table.SUGAR]
    lines.append(
        "Fields: "
        + ", ".join(table.FIELD_INPUTS)
        + " are names with a value per element (point, face, instance) of the geometry the node"
        " taking them works on; arithmetic on them gives fields. Only inputs marked * take a field,"
        " e.g. instance(line(count=n), step, rotation=(0, 0, index * 20))."
    )
    math = sorted({n.overload or n.name for n in (*table.MATH_NODES, *table.VECTOR_NODES)})
    lines.append("Math on numbers (and vectors where it makes sense): " + ", ".join(math))
    return "\n".join(lines)


def system_prompt() -> str:
    return f"{INTRO}\n\nFunctions:\n{function_reference()}"


def messages(instruction: str, examples: Sequence[Example], system: str | None = None) -> list[Message]:
    out: list[Message] = [{"role": "system", "content": system_prompt() if system is None else system}]
    for e in examples:
        out.append({"role": "user", "content": e.instruction})
        out.append({"role": "assistant", "content": e.program.rstrip("\n") + "\n"})
    out.append({"role": "user", "content": instruction})
    return out


def chatml(msgs: Sequence[Message]) -> str:
    """The messages in ChatML, the template of SmolLM2 (and Qwen, and many others), opening the
    assistant's turn: the scoped generator continues this text line by line on /v1/completions."""
    body = "".join(f"<|im_start|>{m['role']}\n{m['content']}<|im_end|>\n" for m in msgs)
    return body + "<|im_start|>assistant\n"


def fit_examples(examples: Sequence[Example], budget_chars: int, per_example: int = 0) -> list[Example]:
    """The best examples that fit the context budget (a small model has a small window), each
    costing its text and `per_example` characters of turn markers."""
    out, used = [], 0
    for e in examples:
        size = len(e.program) + len(e.instruction) + per_example
        if used + size > budget_chars:
            continue
        out.append(e)
        used += size
    return out
