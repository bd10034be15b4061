"""What a `pcgc serve` was opened on, and what its pages share: the files, the token, the address
and the one compute thread (the evaluator's caches are not shared between threads)."""

from __future__ import annotations

import asyncio
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from proc3d.serve.workspace import Workspace


@dataclass
class Editor:
    workspace: Workspace
    token: str
    host: str
    port: int
    vertex_limit: int | None = None
    compute: ThreadPoolExecutor = field(default_factory=lambda: ThreadPoolExecutor(1, "pcgc-compute"))

    async def run(self, fn: Any, *args: Any) -> Any:
        """`fn(*args)` on the compute thread, so the event loop keeps answering meanwhile."""
        return await asyncio.get_running_loop().run_in_executor(self.compute, fn, *args)


def name_in(doc: dict[str, Any]) -> str:
    """The file name a message compiles under (diagnostics and exports show it); never a path."""
    name = doc.get("name")
    return os.path.basename(name) if isinstance(name, str) and name else "program.pcg"
