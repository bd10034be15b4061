"""One page's live program: what `compile`, `set`, `format` and `defaults` messages do (docs/editor.md).

Every answer is a JSON-able dict and, for a shape, a geometry frame. A program that stops compiling
leaves the last good one in place, so the page keeps showing its shape and the sliders still move it.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

from proc3d.diagnostics import Diagnostic, PCGError, Source
from proc3d.geometry.model import Model, jsonable
from proc3d.ir.core import Program
from proc3d.serve.errors import error_answer, serve_error
from proc3d.serve.frames import Frames

Answer = tuple[dict[str, Any], bytes | None]


def diagnostic_dict(d: Diagnostic) -> dict[str, Any]:
    span = d.span
    return {
        "code": d.code,
        "severity": d.severity,
        "message": d.message,
        "hint": d.help,
        "notes": list(d.notes),
        "line": span.line if span else None,
        "col": span.col if span else None,
        "end_line": span.end_line if span else None,
        "end_col": span.end_col if span else None,
    }


def _dicts(diags: Any) -> list[dict[str, Any]]:
    return [diagnostic_dict(d) for d in diags]


class Session:
    def __init__(self, vertex_limit: int | None = None, face_limit: int | None = None) -> None:
        self.model: Model | None = None
        self.frames = Frames()
        self._limits = (vertex_limit, face_limit)

    # ── compile ───────────────────────────────────────────────────────────────────────────────

    def compile(self, id_: object, text: str, values: Mapping[str, Any], name: str, exact: bool = False) -> Answer:
        """A new program, keeping the page's values: all of them when `exact` (undo, a reconnect),
        else those whose parameter's default is unchanged (a new default typed in shows)."""
        from proc3d.driver import check_source

        t0 = time.perf_counter()
        try:
            program = check_source(Source(text, name), at_defaults=False)  # the model warns at its values
            model = Model(program, *self._limits)
            if not exact and self.model is not None:
                before = {p.name: (p.type, p.default) for p in self.model.program.params}
                now = {p.name: (p.type, p.default) for p in program.params}
                values = {k: v for k, v in values.items() if k in now and before.get(k) == now[k]}
            kept = self._keep(model, values)
            mesh, curves = model.mesh(), model.curves()
        except PCGError as err:
            return {"type": "program", "id": id_, "ok": False, "diagnostics": _dicts(err.diagnostics)}, None
        self.model = model
        ms = (time.perf_counter() - t0) * 1000
        answer = {
            "type": "program",
            "id": id_,
            "ok": True,
            "diagnostics": _dicts([*program.warnings, *model.warnings, *kept]),
            "params": model.params,
            "values": _jsonable(model.values),
            "parts": _part_lines(program),
        }
        return answer, self.frames.frame(id_, mesh, curves, ms, full=True)

    @staticmethod
    def _keep(model: Model, values: Mapping[str, Any]) -> list[Diagnostic]:
        """The page's values of parameters that still exist; one that no longer fits is dropped
        (its default stands) with a warning saying why."""
        dropped: list[Diagnostic] = []
        names = {p.name for p in model.program.params}
        for name, value in values.items():
            if name not in names:
                continue
            try:
                model.set(**{name: value})
            except PCGError as err:
                first = err.diagnostics[0]
                dropped.append(
                    Diagnostic(
                        first.code,
                        f"kept the default of '{name}': {first.message}",
                        first.span,
                        first.help,
                        severity="warning",
                    )
                )
        return dropped

    # ── set ───────────────────────────────────────────────────────────────────────────────────

    def set(self, id_: object, values: Mapping[str, Any]) -> Answer:
        model = self.model
        if model is None:
            early = serve_error("PCG702", "no program is compiled yet", "send a compile message first")
            return error_answer(id_, early), None
        t0 = time.perf_counter()
        try:
            model.set(**values)
            mesh, curves = model.mesh(), model.curves()
        except PCGError as err:
            state = {"type": "state", "id": id_, "ok": False, "values": _jsonable(model.values)}
            return state | {"warnings": [], "diagnostics": _dicts(err.diagnostics)}, None
        ms = (time.perf_counter() - t0) * 1000
        state = {"type": "state", "id": id_, "ok": True, "values": _jsonable(model.values)}
        answer = state | {"warnings": _dicts(model.warnings), "diagnostics": []}
        return answer, self.frames.frame(id_, mesh, curves, ms, full=False)

    # ── text ──────────────────────────────────────────────────────────────────────────────────

    @staticmethod
    def format(id_: object, text: str, name: str) -> dict[str, Any]:
        from proc3d.lang.formatter import format_module
        from proc3d.lang.parser import parse_source

        try:
            formatted = format_module(parse_source(Source(text, name)), text)
        except PCGError as err:
            return {"type": "formatted", "id": id_, "ok": False, "diagnostics": _dicts(err.diagnostics)}
        return {"type": "formatted", "id": id_, "ok": True, "text": formatted, "diagnostics": []}

    @staticmethod
    def defaults(id_: object, text: str, values: Mapping[str, Any], name: str) -> dict[str, Any]:
        """The text with `values` written as the defaults of its `in` lines (checked as --set)."""
        from proc3d.diagnostics import Diagnostics
        from proc3d.driver import check_source
        from proc3d.ir.passes.specialize import check_values
        from proc3d.lang.rewrite import with_defaults

        try:
            source = Source(text, name)
            program = check_source(source)
            d = Diagnostics(source)
            checked = check_values(program, values, d)
            d.raise_if_errors()
        except PCGError as err:
            return {"type": "defaults", "id": id_, "ok": False, "diagnostics": _dicts(err.diagnostics)}
        rewritten = with_defaults(text, checked, name)
        return {"type": "defaults", "id": id_, "ok": True, "text": rewritten, "diagnostics": []}


def _part_lines(program: Program) -> list[dict[str, Any]]:
    """Each named line's part and the line it is on, for highlighting one from the other."""
    from proc3d.ir.types import GeometryType

    lines: dict[str, int] = {}
    for op, part in program.names.items():
        span = program.spans.get(op)
        if span is not None and isinstance(op.type, GeometryType) and part not in lines:
            lines[part] = span.line
    return [{"name": n, "line": line} for n, line in sorted(lines.items(), key=lambda kv: kv[1])]


def _jsonable(values: Mapping[str, Any]) -> dict[str, Any]:
    return {k: jsonable(v) for k, v in values.items()}
