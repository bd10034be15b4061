"""Where the stage functions run: a local process pool (`--engine local`, the default) or Ray
(`--engine ray`). Both take the same work units and yield each unit's result as it finishes; the
driver orders the results itself, so the engine never changes what is written.

A unit is `(function, args)`; `kind` says what it needs: "cpu" units (validate, render) take a
core each, "io" units (caption, instruct) wait on an endpoint. Units may come in lanes, one per
endpoint (a server per GPU node): at most `limit` units of a lane are in flight at once.
A unit that raises (a bug, a crashed worker) yields an `Failed` for its index, and the batch goes
on: stage functions catch what an item can cause themselves.
"""

from __future__ import annotations

import contextlib
import os
import queue
import threading
from collections import Counter, deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Protocol

from proc3d.dataset.stopping import stop_now

Unit = tuple[Callable[..., Any], tuple[Any, ...]]


@dataclass(frozen=True)
class Failed:
    """A unit that raised instead of returning: every item in it failed with this reason."""

    reason: str


class Engine(Protocol):
    name: str
    workers: int

    def run(
        self, units: Sequence[Unit], kind: str, limit: int, lanes: Sequence[int] = (), serial: bool = False
    ) -> Iterator[tuple[int, Any]]: ...

    def close(self) -> None: ...

    def abort(self) -> None: ...


class Lanes:
    """Which units may start now: each lane's next ones, while fewer than `window` of that lane
    are in flight."""

    def __init__(self, count: int, lanes: Sequence[int], window: int) -> None:
        self.lane = list(lanes) if lanes else [0] * count
        self.queues: dict[int, deque[int]] = {}
        for i in range(count):
            self.queues.setdefault(self.lane[i], deque()).append(i)
        self.busy: Counter[int] = Counter()
        self.window = max(1, window)

    def ready(self) -> Iterator[int]:
        for lane, waiting in self.queues.items():
            while waiting and self.busy[lane] < self.window:
                self.busy[lane] += 1
                yield waiting.popleft()

    def finished(self, i: int) -> None:
        self.busy[self.lane[i]] -= 1


def _call(fn: Callable[..., Any], args: tuple[Any, ...]) -> Any:
    return fn(*args)


def _ignore_interrupts() -> None:
    # Ctrl+C reaches the whole process group: the driver stops the workers, which must not each
    # print a traceback of their own. The driver stops them with SIGTERM, on which a worker undoes
    # what its unit registered (its render folder; its Blender dies with it) and exits.
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, stop_now)


def _reason(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[-1]}" if text else type(err).__name__


class LocalEngine:
    """A process pool of `workers` for cpu units (inline when there is one worker) and daemon
    threads, `limit` per lane, for io units."""

    name = "local"

    def __init__(self, workers: int) -> None:
        self.workers = max(1, workers)
        self._pool: ProcessPoolExecutor | None = None

    def run(
        self, units: Sequence[Unit], kind: str, limit: int, lanes: Sequence[int] = (), serial: bool = False
    ) -> Iterator[tuple[int, Any]]:
        if kind == "cpu" and self.workers == 1:
            for i in range(len(units)):
                fn, args = units[i]
                try:
                    yield i, fn(*args)
                except Exception as err:
                    yield i, Failed(_reason(err))
            return
        if kind == "cpu":
            yield from _bounded(self._cpu_pool, units, Lanes(len(units), (), 1 if serial else self.workers * 2))
            return
        threads = _DaemonThreads(max(1, limit) * max(1, len(set(lanes))))
        try:
            yield from _bounded(lambda renew: threads, units, Lanes(len(units), lanes, limit))
        finally:
            threads.shutdown(wait=False, cancel_futures=True)

    def _cpu_pool(self, renew: bool) -> Executor:
        """The process pool; a new one when `renew` (a worker died and broke the old one)."""
        if renew:
            self.abort()
        if self._pool is None:
            self._pool = ProcessPoolExecutor(self.workers, initializer=_ignore_interrupts)
        return self._pool

    def close(self) -> None:
        """The pool shut down, its idle workers let go: a worker killed while it holds the
        pool's queue lock would leave the others, and the interpreter's exit, waiting forever."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def abort(self) -> None:
        if self._pool is not None:
            # Ctrl+C: queued units are dropped and the workers stopped, not waited for.
            procs = list((getattr(self._pool, "_processes", None) or {}).values())
            self._pool.shutdown(wait=False, cancel_futures=True)
            for proc in procs:
                proc.terminate()
            self._pool = None


class _DaemonThreads(Executor):
    """A thread pool whose threads do not hold the process at exit. concurrent.futures joins its
    own threads when the interpreter ends, so after Ctrl+C the run would wait out every request in
    flight (up to --timeout, three times with retries) before it could stop."""

    def __init__(self, count: int) -> None:
        self._queue: queue.SimpleQueue[tuple[Future[Any], Callable[..., Any], tuple[Any, ...]] | None] = (
            queue.SimpleQueue()
        )
        self._threads = [threading.Thread(target=self._work, daemon=True) for _ in range(count)]
        for t in self._threads:
            t.start()

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        fut: Future[Any] = Future()
        self._queue.put((fut, fn, args))
        return fut

    def _work(self) -> None:
        while (job := self._queue.get()) is not None:
            fut, fn, args = job
            if not fut.set_running_or_notify_cancel():
                continue
            try:
                fut.set_result(fn(*args))
            except BaseException as err:
                fut.set_exception(err)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        if cancel_futures:
            while True:
                try:
                    job = self._queue.get_nowait()
                except queue.Empty:
                    break
                if job is not None:
                    job[0].cancel()
        for _ in self._threads:
            self._queue.put(None)
        if wait:
            for t in self._threads:
                t.join()


def _bounded(pool: Callable[[bool], Executor], units: Sequence[Unit], lanes: Lanes) -> Iterator[tuple[int, Any]]:
    """Only the units `lanes` lets start are submitted: a Ctrl+C has little queued work to drop,
    and a big batch is not pickled into the pool all at once. A process pool broken by a worker
    that died (killed, out of memory, a crash in a native library) fails the units it held and is
    replaced: the batch goes on."""
    pending: dict[Future[Any], int] = {}
    while True:
        for i in lanes.ready():
            fn, args = units[i]
            try:
                fut = pool(False).submit(_call, fn, args)
            except BrokenProcessPool:
                fut = pool(True).submit(_call, fn, args)
            pending[fut] = i
        if not pending:
            return
        done, _ = wait(pending, return_when=FIRST_COMPLETED)
        for fut in done:
            i = pending.pop(fut)
            lanes.finished(i)
            err = fut.exception()
            if isinstance(err, BrokenProcessPool):
                yield i, Failed("a worker process died (killed, out of memory, or a crash)")
            else:
                yield i, (Failed(_reason(err)) if err is not None else fut.result())


class RayEngine:
    """The same units as Ray tasks: cpu units ask for one CPU each; io units for none, with at
    most `limit` in flight (the endpoint's concurrency limit). `address` None starts a local Ray
    of `workers` CPUs; "auto" or "ray://host:10001" joins a cluster, whose nodes must have proc3d
    installed (docs/dataset.md)."""

    name = "ray"

    def __init__(self, workers: int, address: str | None) -> None:
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # no phoning home, no prompt about it
        if address is None:
            os.environ.setdefault("RAY_AUTH_MODE", "disabled")  # a private local Ray: no token file, no warning
        from proc3d.optional import require

        self._ray = require("ray", "pcgc dataset build --engine ray")
        import logging

        options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "logging_level": logging.ERROR}
        if address is None:
            # "local", not None: a bare init would join a cluster that `ray start` left running here.
            options |= {"address": "local", "num_cpus": max(1, workers)}
        else:
            _reachable(address)
            options["address"] = address
        try:
            with _interrupts_deferred():
                self._ray.init(**options)
        except KeyboardInterrupt:
            raise
        except Exception as err:  # no cluster at that address, a Ray of another version, …
            raise _cannot_start(address, (str(err).strip().splitlines() or [type(err).__name__])[0]) from None
        self.workers = int(self._ray.cluster_resources().get("CPU", workers))
        self._remote: dict[tuple[Any, str], Any] = {}

    def run(
        self, units: Sequence[Unit], kind: str, limit: int, lanes: Sequence[int] = (), serial: bool = False
    ) -> Iterator[tuple[int, Any]]:
        ray = self._ray
        window = 1 if serial else self.workers * 2
        order = Lanes(len(units), (), window) if kind == "cpu" else Lanes(len(units), lanes, limit)
        pending: dict[Any, int] = {}
        try:
            while True:
                for i in order.ready():
                    fn, args = units[i]
                    pending[self._task(fn, kind).remote(*args)] = i
                if not pending:
                    return
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    i = pending.pop(ref)
                    order.finished(i)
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

    def abort(self) -> None:
        self._ray.shutdown()


def _cannot_start(address: str | None, why: str) -> Exception:
    from proc3d.diagnostics import Diagnostic, PCGError

    where = f"the Ray cluster at {address}" if address else "a local Ray"
    hint = (
        "start one with `ray start --head` (docs/dataset.md), or drop --address for a local Ray; a cluster "
        "with token authentication (`ray start` since Ray 2.59) needs RAY_AUTH_MODE=token here too"
    )
    return PCGError([Diagnostic("PCG510", f"cannot start {where}: {why}", None, hint)])


def _reachable(address: str) -> None:
    """A cluster's port answers, checked first: Ray itself retries an address where nothing listens
    for many minutes, deaf to Ctrl+C. ("auto" finds a cluster on this machine, or fails at once.)"""
    import socket

    if address == "auto":
        return
    hostport = address.removeprefix("ray://")
    host, _, port = hostport.rpartition(":")
    if not host or not port.isdigit():
        host, port = hostport, "10001" if address.startswith("ray://") else "6379"
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=5).close()
    except OSError as err:
        raise _cannot_start(address, f"nothing answers at {host}:{port} ({err.strerror or err})") from None


@contextlib.contextmanager
def _interrupts_deferred() -> Iterator[None]:
    """Ctrl+C held back until ray.init returns: one that lands while Ray starts its processes
    leaves some of them running for a minute or more after the driver has gone."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    hit: list[int] = []
    old = signal.signal(signal.SIGINT, lambda signum, frame: hit.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
    if hit:
        raise KeyboardInterrupt


def make_engine(name: str, workers: int, address: str | None) -> Engine:
    if name == "ray":
        return RayEngine(workers, address)
    return LocalEngine(workers)
