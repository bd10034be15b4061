"""The editor's Starlette application: the page, files and exports over HTTP, and one WebSocket per
page (page.py). What it was opened on and what its pages share is an `Editor` (editor.py).
"""

from __future__ import annotations

import asyncio
import json
import os
import re
import tempfile
import urllib.parse
from typing import Any

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket

from proc3d.diagnostics import PCGError, Source
from proc3d.lang.parser import MAX_SOURCE_BYTES
from proc3d.serve.completions import node_catalogue
from proc3d.serve.editor import Editor, name_in
from proc3d.serve.guard import Guard, allowed_hosts
from proc3d.serve.page import Page
from proc3d.serve.session import Session, diagnostic_dict

STATIC = os.path.join(os.path.dirname(__file__), "static")
ASSETS = {"editor.js": "text/javascript", "editor.css": "text/css"}
MAX_BODY = 4 * MAX_SOURCE_BYTES  # JSON-escaped text may be longer than the text


def csp(host: str) -> str:
    return (
        "default-src 'self'; script-src 'self'; connect-src 'self' ws://" + host + "; "
        "img-src 'self' blob: data:; style-src 'self' 'unsafe-inline'; base-uri 'none'; frame-ancestors 'none'; "
        "form-action 'none'; object-src 'none'"
    )


class RefusedError(Exception):
    def __init__(self, status: int, code: str, message: str, hint: str, diagnostics: list[Any] | None = None) -> None:
        super().__init__(message)
        self.status, self.code, self.message, self.hint = status, code, message, hint
        self.diagnostics = diagnostics or []


def _refused_from(err: PCGError, status: int = 400) -> RefusedError:
    first = err.diagnostics[0]
    return RefusedError(
        status, first.code, first.message, first.help or "", [diagnostic_dict(d) for d in err.diagnostics]
    )


def build(editor: Editor) -> Guard:
    async def index(request: Request) -> Response:
        return _hardened(FileResponse(os.path.join(STATIC, "index.html"), media_type="text/html"), request)

    async def asset(request: Request) -> Response:
        name = request.path_params["name"]
        if name not in ASSETS:  # a fixed list: nothing else under the package is served
            raise RefusedError(404, "PCG701", f"no asset '{name}'", "the page's assets are " + ", ".join(ASSETS))
        return _hardened(FileResponse(os.path.join(STATIC, name), media_type=ASSETS[name]), request)

    async def session(request: Request) -> Response:
        from proc3d import __version__, backends

        targets = [{"name": form, "ext": ext, "label": label} for form, _, ext, label in backends.output_forms()]
        doc = {
            "workspace": editor.workspace.id,
            "mode": editor.workspace.mode,
            "files": editor.workspace.names(),
            "targets": targets,
            "nodes": node_catalogue(),
            "limits": {"source_bytes": MAX_SOURCE_BYTES},
            "version": __version__,
        }
        return _hardened(JSONResponse(doc), request)

    async def read_file(request: Request) -> Response:
        path = _resolve(request.query_params.get("name"))
        name = os.path.basename(path)
        if not os.path.exists(path):
            return _hardened(JSONResponse({"name": name, "text": "", "mtime": None, "exists": False}), request)

        def read() -> tuple[str, float]:
            from proc3d.driver import read_source

            try:
                text = read_source(path).text
            except PCGError as err:
                raise _refused_from(err) from None
            return text, os.stat(path).st_mtime

        text, mtime = await asyncio.to_thread(read)  # I/O and decoding: not behind a long compile
        return _hardened(JSONResponse({"name": name, "text": text, "mtime": mtime, "exists": True}), request)

    async def write_file(request: Request) -> Response:
        path = _resolve(request.query_params.get("name"))
        body = await _json_body(request)
        text = body.get("text")
        if not isinstance(text, str):
            raise RefusedError(400, "PCG702", "a save needs the program's text", 'send {"text": …}')
        if len(text.encode("utf-8", "surrogatepass")) > MAX_SOURCE_BYTES:
            raise RefusedError(400, "PCG006", f"the program is over the {MAX_SOURCE_BYTES:,}-byte limit", "split it")
        _check_unicode(text)

        def save() -> dict[str, Any]:
            from proc3d.output import write_output

            formatted, note = text, None
            if body.get("format"):
                answer = Session.format(None, text, os.path.basename(path))
                if answer["ok"]:
                    formatted = answer["text"]
                else:
                    note = "saved as typed: it does not parse, so it was not formatted"
            try:
                write_output(path, formatted)
            except PCGError as err:
                raise _refused_from(err) from None
            # Every page watching the file hears of this save too: each knows its own by the mtime.
            return {"name": os.path.basename(path), "text": formatted, "mtime": os.stat(path).st_mtime, "note": note}

        return _hardened(JSONResponse(await editor.run(save)), request)

    async def export(request: Request) -> Response:
        body = await _json_body(request)
        text, values, target = body.get("text"), body.get("values", {}), body.get("target")
        name = name_in(body)
        if not isinstance(text, str) or not isinstance(values, dict) or not isinstance(target, str):
            raise RefusedError(400, "PCG702", "an export needs text, values and a target", "see docs/editor.md")
        _check_unicode(text)
        blob, ext = await editor.run(_export, text, values, target, name)
        stem = os.path.splitext(os.path.basename(name))[0] or "program"
        response = Response(blob, media_type="application/octet-stream")
        response.headers["content-disposition"] = _attachment(stem + ext)
        return _hardened(response, request)

    async def websocket(ws: WebSocket) -> None:
        await ws.accept()
        await Page(editor, ws).serve()

    def _resolve(name: object) -> str:
        try:
            return editor.workspace.resolve(name)
        except PCGError as err:
            raise _refused_from(err, 403) from None

    async def refused(request: Request, exc: Exception) -> Response:
        assert isinstance(exc, RefusedError)
        doc = {"code": exc.code, "message": exc.message, "hint": exc.hint, "diagnostics": exc.diagnostics}
        return _hardened(JSONResponse({"error": doc}, status_code=exc.status), request)

    app = Starlette(
        routes=[
            Route("/", index),
            Route("/static/{name}", asset),
            Route("/api/session", session),
            Route("/api/file", read_file, methods=["GET"]),
            Route("/api/file", write_file, methods=["PUT"]),
            Route("/api/export", export, methods=["POST"]),
            WebSocketRoute("/ws", websocket),
        ],
        exception_handlers={RefusedError: refused},
    )
    return Guard(app, editor.token, allowed_hosts(editor.host, editor.port))


def _hardened(response: Response, request: Request) -> Response:
    response.headers["content-security-policy"] = csp(request.headers.get("host", ""))
    response.headers["x-content-type-options"] = "nosniff"
    response.headers["referrer-policy"] = "no-referrer"  # the URL carries the token
    response.headers["cache-control"] = "no-store"
    return response


async def _json_body(request: Request) -> dict[str, Any]:
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > MAX_BODY:
            raise RefusedError(413, "PCG006", f"the request is over {MAX_BODY:,} bytes", "programs are at most 96 KiB")
        chunks.append(chunk)
    try:
        body = json.loads(b"".join(chunks) or b"{}")
    except (ValueError, RecursionError):  # RecursionError: JSON nested deeper than Python's stack
        raise RefusedError(400, "PCG702", "the request body is not JSON", "send a JSON object") from None
    if not isinstance(body, dict):
        raise RefusedError(400, "PCG702", "the request body is not a JSON object", "send a JSON object")
    return body


def _check_unicode(text: str) -> None:
    """A lone surrogate (JSON can carry one) is no text a file or a compiler can hold: refused."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise RefusedError(400, "PCG702", "the text holds a lone surrogate (not Unicode text)", "retype it") from None


def _attachment(filename: str) -> str:
    ascii_name = re.sub(r"[^A-Za-z0-9._-]", "_", filename)
    return f"attachment; filename=\"{ascii_name}\"; filename*=UTF-8''{urllib.parse.quote(filename)}"


def _export(text: str, values: dict[str, Any], form: str, name: str) -> tuple[bytes, str]:
    """The file `pcgc NAME --target T -o NAME.EXT` writes, as bytes: `form` is a target, or another
    form a target's writer makes (backends.output_forms: `usdz`)."""
    from proc3d import backends
    from proc3d.driver import compile_program, unknown_target

    try:
        found = next(((t, ext) for f, t, ext, _ in backends.output_forms() if f == form), None)
        if found is None:
            raise unknown_target(form, Source(text, name))
        target, ext = found
        tgt = backends.get(target)
        assert tgt is not None
        program, out = compile_program(Source(text, name), target, values)
        writer = backends.writer_for(tgt, "export" + ext)
        if writer is None:
            return (out.encode("utf-8") if isinstance(out, str) else out), ext
        with tempfile.TemporaryDirectory() as tmp:  # the writer makes a file: read it back
            path = os.path.join(tmp, "export" + ext)
            writer(program, out, path)
            with open(path, "rb") as fh:
                return fh.read(), ext
    except PCGError as err:
        raise _refused_from(err) from None
