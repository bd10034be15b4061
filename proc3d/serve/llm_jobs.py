"""The page's Generate and Edit jobs: child processes (llm_job.py) it can watch and cancel."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import sys
from collections.abc import Awaitable, Callable
from typing import Any

Send = Callable[[dict[str, Any]], Awaitable[None]]


class Jobs:
    def __init__(self, send: Send) -> None:
        self._send = send
        self._running: dict[object, asyncio.subprocess.Process] = {}
        self._cancelled: set[object] = set()

    def start(self, id_: object, request: dict[str, Any]) -> asyncio.Task[None]:
        return asyncio.create_task(self._run(id_, request))

    async def cancel(self, id_: object) -> None:
        proc = self._running.get(id_)
        if proc is not None and proc.returncode is None:
            self._cancelled.add(id_)
            proc.send_signal(signal.SIGTERM)

    async def close(self) -> None:
        for id_ in list(self._running):
            await self.cancel(id_)

    async def _run(self, id_: object, request: dict[str, Any]) -> None:
        proc = await asyncio.create_subprocess_exec(
            sys.executable,
            "-m",
            "proc3d.serve.llm_job",
            stdin=asyncio.subprocess.PIPE,
            stdout=asyncio.subprocess.PIPE,
            stderr=asyncio.subprocess.DEVNULL,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        self._running[id_] = proc
        answer: dict[str, Any] = {"type": "llm", "id": id_, "ok": False, "cancelled": False, "diagnostics": []}
        try:
            assert proc.stdin is not None and proc.stdout is not None
            proc.stdin.write(json.dumps(request).encode())
            await proc.stdin.drain()
            proc.stdin.close()
            async for raw in proc.stdout:
                try:
                    line = json.loads(raw)
                except ValueError:
                    continue  # not ours: a library printing to stdout
                if "progress" in line:
                    await self._send({"type": "progress", "id": id_, "message": str(line["progress"])})
                elif "result" in line:
                    answer |= {"ok": True, **line["result"]}
                elif "error" in line:
                    answer["diagnostics"] = line["error"]
            status = await proc.wait()
        finally:
            self._running.pop(id_, None)
        if id_ in self._cancelled:
            self._cancelled.discard(id_)
            answer |= {"ok": False, "cancelled": True}
        elif not answer["ok"] and not answer["diagnostics"]:
            how = f"signal {-status}" if status < 0 else f"status {status}"
            answer["diagnostics"] = [
                {
                    "code": "PCG607",
                    "severity": "error",
                    "message": f"the LLM job ended with {how} before it answered",
                    "hint": "run the same request with pcgc generate or pcgc edit to see its output",
                    "line": None,
                    "col": None,
                    "end_line": None,
                    "end_col": None,
                }
            ]
        await self._send(answer)
