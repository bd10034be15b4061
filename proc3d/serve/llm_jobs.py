"""A page's Generate or Edit job: a child process (llm_job.py) it can watch and cancel.

One job at a time per page (a second one is refused until the first ends or is cancelled); a
cancel may come before the process exists, and a page that leaves ends its job and the model.
"""

from __future__ import annotations

import asyncio
import json
import os
import signal
import sys
from collections.abc import Awaitable, Callable
from typing import Any

from proc3d.diagnostics import Diagnostic
from proc3d.llm.local import die_with_parent
from proc3d.serve.session import diagnostic_dict

Send = Callable[[dict[str, Any]], Awaitable[None]]


class Jobs:
    def __init__(self, send: Send) -> None:
        self._send = send
        self._task: asyncio.Task[None] | None = None
        self._id: object = None
        self._proc: asyncio.subprocess.Process | None = None
        self._cancelled = False

    async def start(self, id_: object, request: dict[str, Any]) -> None:
        if self._task is not None and not self._task.done():
            busy = Diagnostic("PCG702", "a Generate or Edit is still running", None, "cancel it first, or wait for it")
            await self._send(_answer(id_, diagnostics=[diagnostic_dict(busy)]))
            return
        self._id, self._proc, self._cancelled = id_, None, False
        self._task = asyncio.create_task(self._run(id_, request))

    async def cancel(self, id_: object) -> None:
        if self._task is None or self._task.done() or id_ != self._id:
            return
        self._cancelled = True  # seen by _run even if the process does not exist yet
        if self._proc is not None and self._proc.returncode is None:
            self._proc.send_signal(signal.SIGTERM)

    async def close(self) -> None:
        if self._task is not None and not self._task.done():
            if self._proc is not None and self._proc.returncode is None:
                self._proc.kill()  # now, before anything can be cancelled in turn
            self._task.cancel()
            await asyncio.gather(self._task, return_exceptions=True)

    async def _run(self, id_: object, request: dict[str, Any]) -> None:
        # -P: the user's working folder is not put first on the child's sys.path.
        proc = await asyncio.create_subprocess_exec(
            sys.executable,
            "-P",
            "-m",
            "proc3d.serve.llm_job",
            stdin=asyncio.subprocess.PIPE,
            stdout=asyncio.subprocess.PIPE,
            stderr=asyncio.subprocess.DEVNULL,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
            preexec_fn=die_with_parent,  # a server killed outright leaves no job (and no model) behind
        )
        self._proc = proc
        answer = _answer(id_)
        try:
            if self._cancelled:
                proc.send_signal(signal.SIGTERM)
            assert proc.stdin is not None and proc.stdout is not None
            try:
                proc.stdin.write(json.dumps(request).encode())
                await proc.stdin.drain()
                proc.stdin.close()
            except (BrokenPipeError, ConnectionResetError):
                pass  # it died (or was cancelled) before it read the request: its status says so
            async for raw in proc.stdout:  # read to the end, so its pipes are closed here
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
        except asyncio.CancelledError:  # the page left: nothing of its job may stay running
            if proc.returncode is None:
                proc.kill()
            await proc.communicate()  # to the end of its output: the pipes close here, not at exit
            raise
        if self._cancelled:
            answer |= {"ok": False, "cancelled": True}
        elif not answer["ok"] and not answer["diagnostics"]:
            how = f"signal {-status}" if status < 0 else f"status {status}"
            ended = Diagnostic(
                "PCG607",
                f"the LLM job ended with {how} before it answered",
                None,
                "run the same request with pcgc generate or pcgc edit to see its output",
            )
            answer["diagnostics"] = [diagnostic_dict(ended)]
        await self._send(answer)


def _answer(id_: object, diagnostics: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    return {"type": "llm", "id": id_, "ok": False, "cancelled": False, "diagnostics": diagnostics or []}
