"""Where the stage functions run: a local process pool (`--engine local`, the default) or Ray
(`--engine ray`). Both take the same work units and yield each unit's result as it finishes; the
driver orders the results itself, so the engine never changes what is written.

A unit is `(function, args)`; `kind` says what it needs: "cpu" units (validate, render) take a
core each, "io" units (caption, instruct) wait on an endpoint and are limited to `limit` at once.
A unit that raises (a bug, a crashed worker) yields an `Failed` for its index, and the batch goes
on: stage functions catch what an item can cause themselves.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor, wait
from dataclasses import dataclass
from typing import Any, Protocol

Unit = tuple[Callable[..., Any], tuple[Any, ...]]


@dataclass(frozen=True)
class Failed:
    """A unit that raised instead of returning: every item in it failed with this reason."""

    reason: str


class Engine(Protocol):
    name: str
    workers: int

    def run(self, units: Sequence[Unit], kind: str, limit: int) -> Iterator[tuple[int, Any]]: ...

    def close(self) -> None: ...


def _call(fn: Callable[..., Any], args: tuple[Any, ...]) -> Any:
    return fn(*args)


def _ignore_interrupts() -> None:
    # Ctrl+C reaches the whole process group: the driver stops the workers, which must not each
    # print a traceback of their own.
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _reason(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[-1]}" if text else type(err).__name__


class LocalEngine:
    """A process pool of `workers` for cpu units (inline when there is one worker) and a thread
    pool of `limit` for io units."""

    name = "local"

    def __init__(self, workers: int) -> None:
        self.workers = max(1, workers)
        self._pool: ProcessPoolExecutor | None = None

    def run(self, units: Sequence[Unit], kind: str, limit: int) -> Iterator[tuple[int, Any]]:
        if kind == "cpu" and self.workers == 1:
            for i, (fn, args) in enumerate(units):
                try:
                    yield i, fn(*args)
                except Exception as err:
                    yield i, Failed(_reason(err))
            return
        if kind == "cpu":
            if self._pool is None:
                self._pool = ProcessPoolExecutor(self.workers, initializer=_ignore_interrupts)
            yield from _bounded(self._pool, units, self.workers * 2)
        else:
            with ThreadPoolExecutor(max(1, limit)) as threads:
                yield from _bounded(threads, units, max(1, limit))

    def close(self) -> None:
        if self._pool is not None:
            # On Ctrl+C too: queued units are dropped and the workers stopped, not waited for.
            procs = list((getattr(self._pool, "_processes", None) or {}).values())
            self._pool.shutdown(wait=False, cancel_futures=True)
            for proc in procs:
                proc.terminate()
            self._pool = None


def _bounded(pool: Executor, units: Sequence[Unit], window: int) -> Iterator[tuple[int, Any]]:
    """At most `window` units submitted at once: a Ctrl+C has little queued work to drop, and a
    big batch is not pickled into the pool all at once."""
    pending: dict[Future[Any], int] = {}
    todo = iter(enumerate(units))
    while True:
        while len(pending) < window:
            nxt = next(todo, None)
            if nxt is None:
                break
            i, (fn, args) = nxt
            pending[pool.submit(_call, fn, args)] = i
        if not pending:
            return
        done, _ = wait(pending, return_when=FIRST_COMPLETED)
        for fut in done:
            i = pending.pop(fut)
            err = fut.exception()
            yield i, (Failed(_reason(err)) if err is not None else fut.result())


class RayEngine:
    """The same units as Ray tasks: cpu units ask for one CPU each; io units for none, with at
    most `limit` in flight (the endpoint's concurrency limit). `address` None starts a local Ray
    of `workers` CPUs; "auto" or "ray://host:10001" joins a cluster, whose nodes must have proc3d
    installed (docs/dataset.md)."""

    name = "ray"

    def __init__(self, workers: int, address: str | None) -> None:
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # no phoning home, no prompt about it
        os.environ.setdefault("RAY_DEDUP_LOGS", "0")
        from proc3d.optional import require

        self._ray = require("ray", "pcgc dataset build --engine ray")
        import logging

        options: dict[str, Any] = {
            "include_dashboard": False,
            "log_to_driver": False,
            "logging_level": logging.ERROR,
            "configure_logging": True,
        }
        if address is None:
            options["num_cpus"] = max(1, workers)
        else:
            options["address"] = address
        try:
            self._ray.init(**options)
        except Exception as err:  # no cluster at that address, a Ray of another version, …
            from proc3d.diagnostics import Diagnostic, PCGError

            where = f"the Ray cluster at {address}" if address else "a local Ray"
            first = (str(err).strip().splitlines() or [type(err).__name__])[0]
            hint = "start one with `ray start --head` (docs/dataset.md), or drop --address for a local Ray"
            raise PCGError([Diagnostic("PCG510", f"cannot start {where}: {first}", None, hint)]) from None
        self.workers = int(self._ray.cluster_resources().get("CPU", workers))
        self._remote: dict[tuple[Any, str], Any] = {}

    def run(self, units: Sequence[Unit], kind: str, limit: int) -> Iterator[tuple[int, Any]]:
        ray = self._ray
        window = self.workers * 2 if kind == "cpu" else max(1, limit)
        pending: dict[Any, int] = {}
        todo = iter(enumerate(units))
        try:
            while True:
                while len(pending) < window:
                    nxt = next(todo, None)
                    if nxt is None:
                        break
                    i, (fn, args) = nxt
                    pending[self._task(fn, kind).remote(*args)] = i
                if not pending:
                    return
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    i = pending.pop(ref)
                    try:
                        yield i, ray.get(ref)
                    except Exception as err:  # RayTaskError wraps the unit's own exception
                        cause = getattr(err, "cause", None)
                        yield i, Failed(_reason(cause if isinstance(cause, BaseException) else err))
        finally:
            for ref in pending:  # Ctrl+C, or the driver stopped reading: stop what is still running
                ray.cancel(ref, force=True)

    def _task(self, fn: Callable[..., Any], kind: str) -> Any:
        if (fn, kind) not in self._remote:
            cpus = 1 if kind == "cpu" else 0
            self._remote[fn, kind] = self._ray.remote(num_cpus=cpus, max_retries=0)(fn)
        return self._remote[fn, kind]

    def close(self) -> None:
        self._ray.shutdown()


def make_engine(name: str, workers: int, address: str | None) -> Engine:
    if name == "ray":
        return RayEngine(workers, address)
    return LocalEngine(workers)
