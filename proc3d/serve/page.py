"""One page's WebSocket: read messages, queue them, answer in order (docs/editor.md).

A `set` behind a `set` replaces it, and a `compile` behind a `compile` too, so a fast drag or fast
typing never queues stale work; Generate and Edit jobs and the file watch run beside the queue.
Nothing a page sends ends its connection: a message that cannot be understood gets an `error`, and
a failure of ours is logged and answered, not left to end the worker.
"""

from __future__ import annotations

import asyncio
import json
import logging
import os
from collections import deque
from typing import Any

from starlette.websockets import WebSocket, WebSocketDisconnect

from proc3d.diagnostics import PCGError
from proc3d.lang.parser import MAX_SOURCE_BYTES
from proc3d.serve.editor import Editor, name_in
from proc3d.serve.errors import error_answer, serve_error
from proc3d.serve.llm_jobs import Jobs
from proc3d.serve.session import Session

MESSAGE_TYPES = ("compile", "set", "format", "defaults", "generate", "edit", "cancel", "watch")
POLL_SECONDS = 0.5
MAX_QUEUE = 64  # messages waiting for the compute thread; past it a page is told to slow down
_LOG = logging.getLogger("pcgc.serve")


class Page:
    def __init__(self, editor: Editor, ws: WebSocket) -> None:
        self.editor = editor
        self.ws = ws
        self.session = Session(editor.vertex_limit)
        self.queue: deque[dict[str, Any]] = deque()
        self.wake = asyncio.Event()
        self.jobs = Jobs(self.send_json)
        self.send_lock = asyncio.Lock()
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
            if self.watching is not None:
                self.watching.cancel()
            await self.jobs.close()  # a job of a page that left is ended, with its model

    async def _take(self, text: str | None) -> None:
        try:
            msg = parse_message(text)
        except PCGError as err:
            await self.send_json(error_answer(_id_of(text), err))
            return
        id_, kind = msg.get("id"), msg["type"]
        if kind in ("generate", "edit"):
            await self.jobs.start(id_, msg | {"kind": kind})
        elif kind == "cancel":
            await self.jobs.cancel(id_)
        elif kind == "watch":
            try:
                path = self.editor.workspace.resolve(msg["name"])
            except PCGError as err:
                await self.send_json(error_answer(id_, err))
                return
            if self.watching is not None:
                self.watching.cancel()  # one file at a time: the page watches the one it shows
            self.watching = asyncio.create_task(self._watch(path))
        else:
            self._queue(msg)

    def _queue(self, msg: dict[str, Any]) -> None:
        last = self.queue[-1] if self.queue else None
        if last is not None and last["type"] == msg["type"] == "set":
            last["values"] = {**last["values"], **msg["values"]}  # coalesced: only the newest is computed
            last["id"] = msg.get("id")
        elif last is not None and last["type"] == msg["type"] == "compile":
            self.queue[-1] = msg  # the page shows only the newest compile's answer
        elif len(self.queue) >= MAX_QUEUE:
            busy = serve_error("PCG702", "too many messages are waiting", "wait for the answers before sending more")
            self._spawn_send(error_answer(msg.get("id"), busy))
            return
        else:
            self.queue.append(msg)
        self.wake.set()

    def _spawn_send(self, doc: dict[str, Any]) -> None:
        task = asyncio.create_task(self.send_json(doc))
        _PENDING.add(task)
        task.add_done_callback(_PENDING.discard)

    async def _work(self) -> None:
        while True:
            await self.wake.wait()
            self.wake.clear()
            while self.queue:
                msg = self.queue.popleft()
                try:
                    answer, frame = await self.editor.run(self._answer, msg)
                except Exception:  # a bug of ours: logged, answered, and the page goes on
                    _LOG.exception("pcgc serve: a %s message failed", msg["type"])
                    failed = serve_error("PCG702", f"the server could not answer this {msg['type']}", _BUG_HINT)
                    answer, frame = error_answer(msg.get("id"), failed), None
                await self.send_json(answer)
                if frame is not None:
                    await self.send_frame(frame)

    def _answer(self, msg: dict[str, Any]) -> tuple[dict[str, Any], bytes | None]:
        s, id_, kind = self.session, msg.get("id"), msg["type"]
        name = name_in(msg)
        if kind == "compile":
            return s.compile(id_, msg["text"], msg.get("values") or {}, name, msg.get("exact") is True)
        if kind == "set":
            return s.set(id_, msg["values"])
        if kind == "format":
            return s.format(id_, msg["text"], name), None
        return s.defaults(id_, msg["text"], msg.get("values") or {}, name), None

    async def _watch(self, path: str) -> None:
        """Announce a change once the file has held still for a poll: another program writing it
        in place (truncate, then write) is not announced half-written."""
        told = seen = _stat(path)
        while True:
            await asyncio.sleep(POLL_SECONDS)
            now = _stat(path)
            if now == seen and now != told:
                told = now
                mtime = now[2] if now is not None else None  # st_mtime, as the file routes give it
                await self.send_json({"type": "disk", "name": os.path.basename(path), "mtime": mtime})
            seen = now


_PENDING: set[asyncio.Task[None]] = set()  # sends in flight, held so they are not collected
_PROTOCOL_HINT = "the page and the server disagree on the protocol (docs/editor.md); reload the page"
_BUG_HINT = "this is a bug in pcgc serve: its console shows the details; please report them"


def parse_message(text: str | None) -> dict[str, Any]:
    """A WebSocket message as a checked dict, or PCG702 saying what is wrong with it."""
    if text is None:
        raise _malformed("the editor sends JSON text messages, not binary ones")
    try:
        msg = json.loads(text)
    except (ValueError, RecursionError):  # RecursionError: nested deeper than Python's stack
        raise _malformed("a message that is not JSON") from None
    if not isinstance(msg, dict) or msg.get("type") not in MESSAGE_TYPES:
        kind = msg.get("type") if isinstance(msg, dict) else None
        raise _malformed(f"an unknown message type {json.dumps(kind)}")
    if not (msg.get("id") is None or isinstance(msg.get("id"), int | str)):
        raise _malformed("a message id is a number or a string")
    problem = _shape_problem(msg)
    if problem:
        raise _malformed(problem)
    return msg


def _malformed(problem: str) -> PCGError:
    return serve_error("PCG702", problem, _PROTOCOL_HINT)


def _id_of(text: str | None) -> object:
    try:
        msg = json.loads(text or "")
    except (ValueError, RecursionError):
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
    for key in ("text", "prompt", "instruction", "name"):
        value = msg.get(key)
        if not isinstance(value, str):
            continue
        try:
            size = len(value.encode("utf-8"))
        except UnicodeEncodeError:
            return f"'{key}' holds a lone surrogate (not Unicode text)"
        if key != "text" and size > MAX_SOURCE_BYTES:  # a long text gets PCG006 from the compiler, on the page
            return f"'{key}' is over the {MAX_SOURCE_BYTES:,}-byte limit of a program"
    return None


def _stat(path: str) -> tuple[int, int, float] | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size, st.st_mtime
