"""Who may talk to the editor: a pure ASGI wrapper that every HTTP request and WebSocket passes.

The server writes files and runs an LLM, so a page the user happens to visit must not drive it:
- the run's token is required (`?token=` or the `X-PCGC-Token` header), except for the page's
  bundled scripts and styles under /static/, which hold no secret (they ship in the wheel). No
  cookie: cookies on 127.0.0.1 go to every port, so one would hand the token to any local server;
- the Host header must name this server, so a DNS-rebound name is refused;
- an Origin, when sent, must be this server's own, and a WebSocket must send one.
"""

from __future__ import annotations

import hmac
import json
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any
from urllib.parse import parse_qs

from proc3d.diagnostics import PCGError
from proc3d.serve.errors import serve_error

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
SendFn = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, SendFn], Awaitable[None]]

HEADER = "x-pcgc-token"
PUBLIC = "/static/"


def allowed_hosts(host: str, port: int) -> frozenset[str]:
    names = {host, "127.0.0.1", "localhost"} if host in ("127.0.0.1", "localhost") else {host}
    bracketed = {f"[{n}]" if ":" in n else n for n in names}
    hosts = {f"{n}:{port}".lower() for n in bracketed}
    if port == 80:  # browsers leave the default port out of Host and Origin
        hosts |= {n.lower() for n in bracketed}
    return frozenset(hosts)


class Guard:
    def __init__(self, app: ASGIApp, token: str, hosts: frozenset[str]) -> None:
        self.app = app
        self.token = token
        self.hosts = hosts

    async def __call__(self, scope: Scope, receive: Receive, send: SendFn) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        refusal = self.refusal(scope)
        if refusal is None:
            await self.app(scope, receive, send)
        elif scope["type"] == "websocket":
            await receive()  # websocket.connect
            await send({"type": "websocket.close", "code": 1008, "reason": refusal})  # before accept: HTTP 403
        else:
            doc = {"code": "PCG703", "message": f"request refused: {refusal}", "hint": _HINT}
            body = json.dumps({"error": doc}).encode()
            headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
            await send({"type": "http.response.start", "status": 403, "headers": headers})
            await send({"type": "http.response.body", "body": body})

    def refusal(self, scope: Scope) -> str | None:
        """Why this request is refused, or None."""
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        host = headers.get("host", "").lower()
        if host not in self.hosts:
            return f"the Host '{host}' is not this server"
        origin = headers.get("origin")
        if origin is None and scope["type"] == "websocket":
            return "a WebSocket must come from the editor's page"
        if origin is not None and origin.lower() != f"http://{host}":
            return f"requests from '{origin}' are not allowed"
        if scope["type"] == "http" and scope.get("path", "").startswith(PUBLIC):
            return None
        if not any(hmac.compare_digest(t.encode(), self.token.encode()) for t in _tokens(scope, headers)):
            return "a missing or wrong token"
        return None


_HINT = "open the URL that `pcgc serve` printed, with its ?token="


def refusal_error(reason: str) -> PCGError:
    return serve_error("PCG703", f"request refused: {reason}", _HINT)


def _tokens(scope: Scope, headers: dict[str, str]) -> list[str]:
    found = parse_qs(scope.get("query_string", b"").decode("latin-1")).get("token", [])
    if HEADER in headers:
        found.append(headers[HEADER])
    return found
