"""The editor's Starlette application: the page, files, exports, and one WebSocket per page.

Compiling and evaluating run on one worker thread (the evaluator's caches are not shared between
threads), so the event loop keeps answering while a big program computes.
"""

from __future__ import annotations

import asyncio
import json
import os
import re
import tempfile
import urllib.parse
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket, WebSocketDisconnect

from proc3d.diagnostics import Diagnostic, PCGError, Source
from proc3d.lang.parser import MAX_SOURCE_BYTES
from proc3d.serve.completions import node_catalogue
from proc3d.serve.guard import COOKIE, Guard, allowed_hosts
from proc3d.serve.llm_jobs import Jobs
from proc3d.serve.session import Session, diagnostic_dict
from proc3d.serve.workspace import Workspace

STATIC = os.path.join(os.path.dirname(__file__), "static")
ASSETS = {"editor.js": "text/javascript", "editor.css": "text/css"}
MAX_BODY = 4 * MAX_SOURCE_BYTES  # JSON-escaped text may be longer than the text
MESSAGE_TYPES = ("compile", "set", "format", "defaults", "generate", "edit", "cancel", "watch")
POLL_SECONDS = 0.5


def csp(host: str) -> str:
    return (
        "default-src 'self'; script-src 'self'; connect-src 'self' ws://" + host + "; "
        "img-src 'self' blob: data:; style-src 'self' 'unsafe-inline'; base-uri 'none'; frame-ancestors 'none'"
    )


@dataclass
class Editor:
    """What the server was opened on and what it shares between pages."""

    workspace: Workspace
    token: str
    host: str
    port: int
    vertex_limit: int | None = None
    compute: ThreadPoolExecutor = field(default_factory=lambda: ThreadPoolExecutor(1, "pcgc-compute"))
    own_writes: dict[str, tuple[int, int]] = field(default_factory=dict)  # path -> (mtime_ns, size) we wrote

    async def run(self, fn: Any, *args: Any) -> Any:
        return await asyncio.get_running_loop().run_in_executor(self.compute, fn, *args)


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
        response = FileResponse(os.path.join(STATIC, "index.html"), media_type="text/html")
        response.set_cookie(COOKIE, editor.token, httponly=True, samesite="strict", path="/")
        return _hardened(response, request)

    async def asset(request: Request) -> Response:
        name = request.path_params["name"]
        if name not in ASSETS:  # a fixed list: nothing else under the package is served
            raise RefusedError(404, "PCG701", f"no asset '{name}'", "the page's assets are " + ", ".join(ASSETS))
        return _hardened(FileResponse(os.path.join(STATIC, name), media_type=ASSETS[name]), request)

    async def session(request: Request) -> Response:
        from proc3d import __version__, backends

        targets = []
        for name in backends.available():
            tgt = backends.get(name)
            assert tgt is not None
            targets.append({"name": name, "ext": tgt.extension, "label": tgt.description})
            if name == "usd":
                targets += [
                    {"name": "usdc", "ext": ".usdc", "label": "OpenUSD crate (binary)"},
                    {"name": "usdz", "ext": ".usdz", "label": "OpenUSD package (.usdz)"},
                ]
        doc = {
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

        text, mtime = await editor.run(read)
        return _hardened(JSONResponse({"name": name, "text": text, "mtime": mtime, "exists": True}), request)

    async def write_file(request: Request) -> Response:
        path = _resolve(request.query_params.get("name"))
        body = await _json_body(request)
        text = body.get("text")
        if not isinstance(text, str):
            raise RefusedError(400, "PCG702", "a save needs the program's text", 'send {"text": …}')
        if len(text.encode("utf-8", "surrogatepass")) > MAX_SOURCE_BYTES:
            raise RefusedError(400, "PCG006", f"the program is over the {MAX_SOURCE_BYTES:,}-byte limit", "split it")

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
            st = os.stat(path)
            editor.own_writes[path] = (st.st_mtime_ns, st.st_size)
            return {"name": os.path.basename(path), "text": formatted, "mtime": st.st_mtime, "note": note}

        return _hardened(JSONResponse(await editor.run(save)), request)

    async def export(request: Request) -> Response:
        body = await _json_body(request)
        text, values, target = body.get("text"), body.get("values") or {}, body.get("target")
        name = _name_in(body)
        if not isinstance(text, str) or not isinstance(values, dict) or not isinstance(target, str):
            raise RefusedError(400, "PCG702", "an export needs text, values and a target", "see docs/editor.md")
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
    except ValueError:
        raise RefusedError(400, "PCG702", "the request body is not JSON", "send a JSON object") from None
    if not isinstance(body, dict):
        raise RefusedError(400, "PCG702", "the request body is not a JSON object", "send a JSON object")
    return body


def _name_in(doc: dict[str, Any]) -> str:
    """The file name a message compiles under (diagnostics and exports show it); never a path."""
    name = doc.get("name")
    return os.path.basename(name) if isinstance(name, str) and name else "program.pcg"


def _attachment(filename: str) -> str:
    ascii_name = re.sub(r"[^A-Za-z0-9._-]", "_", filename)
    return f"attachment; filename=\"{ascii_name}\"; filename*=UTF-8''{urllib.parse.quote(filename)}"


def _export(text: str, values: dict[str, Any], target: str, name: str) -> tuple[bytes, str]:
    """The file `pcgc NAME --target T -o NAME.EXT` writes, as bytes."""
    from proc3d import backends
    from proc3d.driver import compile_program

    binary = target if target in ("usdc", "usdz") else None
    tgt = backends.get("usd" if binary else target)
    try:
        if tgt is None:
            from proc3d.driver import unknown_target

            raise unknown_target(target, Source(text, name))
        program, out = compile_program(Source(text, name), tgt.name, values)
        if binary is None:
            return (out.encode("utf-8") if isinstance(out, str) else out), tgt.extension
        from proc3d.backends.usd import write_binary

        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "export." + binary)
            write_binary(program, str(out), path)
            with open(path, "rb") as fh:
                return fh.read(), "." + binary
    except PCGError as err:
        raise _refused_from(err) from None


# ── one page's WebSocket ─────────────────────────────────────────────────────────────────────


class Page:
    """Reads messages, queues them (a `set` behind a `set` replaces it: only the newest is
    computed), answers in order, and runs LLM jobs and the file watch beside that."""

    def __init__(self, editor: Editor, ws: WebSocket) -> None:
        self.editor = editor
        self.ws = ws
        self.session = Session(editor.vertex_limit)
        self.queue: deque[dict[str, Any]] = deque()
        self.wake = asyncio.Event()
        self.jobs = Jobs(self.send_json)
        self.send_lock = asyncio.Lock()
        self.tasks: set[asyncio.Task[Any]] = set()
        self.watching: asyncio.Task[None] | None = None

    async def send_json(self, doc: dict[str, Any]) -> None:
        async with self.send_lock:
            await self.ws.send_text(json.dumps(doc))

    async def send_frame(self, frame: bytes) -> None:
        async with self.send_lock:
            await self.ws.send_bytes(frame)

    async def serve(self) -> None:
        worker = asyncio.create_task(self._work())
        try:
            while True:
                message = await self.ws.receive()
                if message["type"] == "websocket.disconnect":
                    break
                await self._take(message.get("text"))
        except WebSocketDisconnect:
            pass
        finally:
            worker.cancel()
            for task in self.tasks:
                task.cancel()
            await self.jobs.close()

    async def _take(self, text: str | None) -> None:
        try:
            msg = parse_message(text)
        except PCGError as err:
            d = err.diagnostics[0]
            answer = {"type": "error", "id": _id_of(text), "code": d.code, "message": d.message, "hint": d.help}
            await self.send_json(answer)
            return
        id_ = msg.get("id")
        kind = msg["type"]
        if kind in ("generate", "edit"):
            self._spawn(self.jobs.start(id_, msg | {"kind": kind}))
        elif kind == "cancel":
            await self.jobs.cancel(id_)
        elif kind == "watch":
            try:
                path = self.editor.workspace.resolve(msg.get("name"))
            except PCGError as err:
                d = err.diagnostics[0]
                await self.send_json({"type": "error", "id": id_, "code": d.code, "message": d.message, "hint": d.help})
                return
            if self.watching is not None:
                self.watching.cancel()  # one file at a time: the page watches the one it shows
            self.watching = asyncio.create_task(self._watch(path))
            self._spawn(self.watching)
        else:
            last = self.queue[-1] if self.queue else None
            if kind == "set" and last is not None and last["type"] == "set":
                last["values"] = {**last["values"], **msg["values"]}  # coalesced: only the newest is computed
                last["id"] = id_
            else:
                self.queue.append(msg)
            self.wake.set()

    def _spawn(self, task: asyncio.Task[Any]) -> None:
        self.tasks.add(task)
        task.add_done_callback(self.tasks.discard)

    async def _work(self) -> None:
        while True:
            await self.wake.wait()
            self.wake.clear()
            while self.queue:
                msg = self.queue.popleft()
                answer, frame = await self.editor.run(self._answer, msg)
                await self.send_json(answer)
                if frame is not None:
                    await self.send_frame(frame)

    def _answer(self, msg: dict[str, Any]) -> tuple[dict[str, Any], bytes | None]:
        s, id_, kind = self.session, msg.get("id"), msg["type"]
        name = _name_in(msg)
        if kind == "compile":
            return s.compile(id_, msg["text"], msg.get("values") or {}, name, msg.get("exact") is True)
        if kind == "set":
            return s.set(id_, msg["values"])
        if kind == "format":
            return s.format(id_, msg["text"], name), None
        return s.defaults(id_, msg["text"], msg.get("values") or {}, name), None

    async def _watch(self, path: str) -> None:
        last = _stat(path)
        while True:
            await asyncio.sleep(POLL_SECONDS)
            now = _stat(path)
            if now == last:
                continue
            last = now
            if now is not None and self.editor.own_writes.get(path) == now:
                continue  # our own save
            mtime = os.stat(path).st_mtime if now is not None else None
            await self.send_json({"type": "disk", "name": os.path.basename(path), "mtime": mtime})


_PROTOCOL_HINT = "the page and the server disagree on the protocol (docs/editor.md); reload the page"


def message_error(problem: str) -> PCGError:
    return PCGError([Diagnostic("PCG702", problem, None, _PROTOCOL_HINT)], Source("", "pcgc serve"))


def parse_message(text: str | None) -> dict[str, Any]:
    """A WebSocket message as a checked dict, or PCG702 saying what is wrong with it."""
    if text is None:
        raise message_error("the editor sends JSON text messages, not binary ones")
    try:
        msg = json.loads(text)
    except ValueError:
        raise message_error("a message that is not JSON") from None
    if not isinstance(msg, dict) or msg.get("type") not in MESSAGE_TYPES:
        kind = msg.get("type") if isinstance(msg, dict) else None
        raise message_error(f"an unknown message type {json.dumps(kind)}")
    if not (msg.get("id") is None or isinstance(msg.get("id"), int | str)):
        raise message_error("a message id is a number or a string")
    problem = _shape_problem(msg)
    if problem:
        raise message_error(problem)
    return msg


def _id_of(text: str | None) -> object:
    try:
        msg = json.loads(text or "")
    except ValueError:
        return None
    id_ = msg.get("id") if isinstance(msg, dict) else None
    return id_ if isinstance(id_, int | str) else None


_FIELDS: dict[str, dict[str, type | tuple[type, ...]]] = {
    "compile": {"text": str, "values": (dict, type(None))},
    "set": {"values": dict},
    "format": {"text": str},
    "defaults": {"text": str, "values": (dict, type(None))},
    "generate": {"prompt": str},
    "edit": {"text": str, "instruction": str},
    "cancel": {},
    "watch": {"name": str},
}


def _shape_problem(msg: dict[str, Any]) -> str | None:
    for key, kind in _FIELDS[msg["type"]].items():
        if not isinstance(msg.get(key), kind):
            return f"a {msg['type']} message needs '{key}'"
    for key in ("prompt", "instruction"):  # a long text gets PCG006 from the compiler, on the page
        value = msg.get(key)
        if isinstance(value, str) and len(value) > MAX_SOURCE_BYTES:
            return f"'{key}' is over the {MAX_SOURCE_BYTES:,}-byte limit of a program"
    return None


def _stat(path: str) -> tuple[int, int] | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size
