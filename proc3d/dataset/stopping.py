"""What a pool's worker must undo when it is stopped mid-unit (SIGTERM from the driver on Ctrl+C):
each unit registers it here, and the stop runs it and exits. Nothing is raised into the unit: a
signal's exception can land anywhere, even in a __del__, where Python only prints it."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator

_undo: list[Callable[[], None]] = []


@contextlib.contextmanager
def on_stop(undo: Callable[[], None]) -> Iterator[None]:
    _undo.append(undo)
    try:
        yield
    finally:
        _undo.remove(undo)


def stop_now(signum: int = 0, frame: object = None) -> None:
    for undo in reversed(_undo):
        with contextlib.suppress(Exception):
            undo()
    os._exit(143)
