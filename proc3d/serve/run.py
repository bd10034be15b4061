"""Start the editor: uvicorn on 127.0.0.1, one URL with this run's token, Ctrl+C to stop."""

from __future__ import annotations

import errno
import os
import secrets
import socket
import sys

from proc3d.serve.errors import serve_error as _error

MAX_MESSAGE = 1024 * 1024  # a WebSocket message: room for a program at the limit, JSON-escaped


def bind(host: str, port: int) -> socket.socket:
    """The listening socket, bound before uvicorn starts so a busy port is a diagnostic (PCG700)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    # IPPROTO_TCP, not 0: asyncio sets TCP_NODELAY only on sockets that say they are TCP, and
    # without it the frame after each answer waited ~40 ms for a delayed ACK.
    sock = socket.socket(family, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as err:
        sock.close()
        where = f"{host}:{port}"
        if err.errno == errno.EADDRINUSE:
            hint = f"another program (often another pcgc serve) has it: try --port {port + 1} (0: any free port)"
            raise _error("PCG700", f"port {port} on {host} is in use", hint) from None
        if err.errno in (errno.EADDRNOTAVAIL, errno.EAFNOSUPPORT):
            why = f"cannot listen on {where}: this machine has no such address"
            raise _error("PCG700", why, "use --host 127.0.0.1") from None
        raise _error("PCG700", f"cannot listen on {where}: {err.strerror}", "try another --port") from None
    sock.listen(64)
    return sock


def serve(path: str, host: str, port: int, open_browser: bool, vertex_limit: int | None = None) -> int:
    import uvicorn

    from proc3d.serve.app import build
    from proc3d.serve.editor import Editor
    from proc3d.serve.workspace import Workspace

    workspace = Workspace.open(path)
    sock = bind(host, port)
    port = sock.getsockname()[1]
    token = _token()
    shown = f"[{host}]" if ":" in host else host
    url = f"http://{shown}:{port}/?token={token}"
    editor = Editor(workspace, token, host, port, vertex_limit)
    what = f"the .pcg files in {path}" if workspace.mode == "folder" else path
    print(f"pcgc serve: editing {what}\n  {url}\n(Ctrl+C stops it)", file=sys.stderr, flush=True)
    if host not in ("127.0.0.1", "localhost", "::1"):
        print(
            f"pcgc serve: warning: listening on {host}: other machines can reach this server, and the token "
            "travels in plain HTTP",
            file=sys.stderr,
        )
    if open_browser:
        import webbrowser

        webbrowser.open(url)
    config = uvicorn.Config(
        build(editor),
        log_level="warning",
        ws_max_size=MAX_MESSAGE,
        ws="websockets-sansio",
        proxy_headers=False,  # nothing sits in front of it: X-Forwarded-* from a page are not to be believed
        lifespan="off",
        access_log=False,
        server_header=False,
    )
    server = uvicorn.Server(config)
    try:
        server.run(sockets=[sock])  # uvicorn stops on SIGINT/SIGTERM, then raises the signal again
    finally:
        editor.compute.shutdown(wait=False, cancel_futures=True)
        sock.close()
        print("pcgc serve: stopped", file=sys.stderr)
    return 0


def _token() -> str:
    """A fresh random token per run, or PCGC_SERVE_TOKEN's, so that an open page survives a restart."""
    given = os.environ.get("PCGC_SERVE_TOKEN", "")
    if not given:
        return secrets.token_hex(24)
    if len(given) < 32 or not given.isascii() or not given.isalnum():
        hint = "use 32 or more letters and digits, e.g. python -c 'import secrets; print(secrets.token_hex(24))'"
        raise _error("PCG703", "PCGC_SERVE_TOKEN is too short or not letters and digits", hint)
    return given
