"""The Customizer: a tab per PCG group, a parameter per entry with its label and description in the
comment above, and a slider `// [min:step:max]` per ranged number."""

from __future__ import annotations

import math

from proc3d import literals
from proc3d.backends.templating import comment
from proc3d.ir.core import ParamSpec, Program


def step(spec: ParamSpec) -> str:
    """A slider step that lands on the default and both ends: a power of ten near 1/100 of the range."""
    if spec.type.name == "int":
        return "1"
    assert spec.min is not None and spec.max is not None
    span = float(spec.max) - float(spec.min)
    # A span so small that a hundredth of it underflows (a bound of 5e-324) has no useful step.
    s = 10.0 ** math.floor(math.log10(span / 100)) if span / 100 > 1e-300 else 0.01
    values = [float(spec.min), float(spec.max)]
    values += list(spec.default) if isinstance(spec.default, tuple) else [float(spec.default)]
    while s > 1e-6 and any(abs(v / s - round(v / s)) > 1e-6 for v in values):
        s /= 10
    return literals.openscad(float(f"{s:.0e}"))


def customizer(program: Program, names: dict[str, str]) -> list[str]:
    groups: dict[str, list[ParamSpec]] = {}
    for p in program.params:
        groups.setdefault(p.group or "", []).append(p)
    lines: list[str] = []
    for group, params in groups.items():
        title = comment(group.replace("_", " ").capitalize()) if group else "Parameters"  # in /* */
        lines += [f"/* [{title}] */", ""]
        for p in params:
            about = p.display_label + (f": {p.description}" if p.description else "")
            line = f"{names[p.name]} = {literals.openscad(p.default)};"
            if p.min is not None and p.max is not None and p.type.name != "bool":
                line += f" // [{literals.openscad(p.min)}:{step(p)}:{literals.openscad(p.max)}]"
            lines += [f"// {comment(about)}", line, ""]
    return lines
