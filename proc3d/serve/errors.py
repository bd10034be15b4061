"""The editor's refusals: one diagnostic, reported under `pcgc serve` (it has no source line)."""

from __future__ import annotations

from proc3d.diagnostics import Diagnostic, PCGError, Source


def serve_error(code: str, message: str, hint: str) -> PCGError:
    return PCGError([Diagnostic(code, message, None, hint)], Source("", "pcgc serve"))


def error_answer(id_: object, err: PCGError) -> dict[str, object]:
    """The WebSocket's `error` message for a refusal."""
    d = err.diagnostics[0]
    return {"type": "error", "id": id_, "code": d.code, "message": d.message, "hint": d.help}
