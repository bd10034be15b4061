"""Fuzz the compiler: mutated programs through `check`, every target's emitter and the live Model.

    python tools/fuzz.py --count 20000 --seed 1 -j 2 --out fuzz-out     # a run (resumes in fuzz-out)
    python tools/fuzz.py --count 5000 --start 20000 --seed 1 ...       # the next shard of the same run
    python tools/fuzz.py --replay case.pcg [--name NAME]               # one file, in this process

Case i of seed s is a function of (s, i) only (tools/pcg_mutate.py), so a run is deterministic,
shards split by --start/--count, and a finding is reproduced from its index. Each case runs phase
by phase in a worker process: `check`, then `emit:<target>` for every target (emitting only,
nothing is run in Blender or OpenSCAD), then `model` (proc3d.geometry.model.Model at the defaults
and at each parameter's min and max, plus NaN and infinity through the API).

Every phase ends in one of: ok; a diagnostic (PCGError: expected, but checked for a catalogue code,
a span on the line the lexer counted and a hint); or a finding. Findings are any other exception
(`crash`, `memory` under the worker's RLIMIT_AS cap), a worker that `died` (a signal), a phase
over --time-limit (`slow`, or `timeout` when killed at twice the limit: the stack at the limit is
kept; the time is the compile's, without the oracles, and the model's slowest setting), output
that fails its format's own reader or carries NaN, inf, a float32 overflow or the input's
injection marker (tools/fuzz_oracles.py), a numpy RuntimeWarning (a NaN computed on the
way), the API accepting a non-finite value, and the Model disagreeing with the STL target.

Each finding is deduplicated by its kind and the deepest proc3d frame (or the oracle's words), and
the smallest case of each is shrunk by delta debugging (lines, then tokens). The run writes
results.jsonl (one line per case: resumable), summary.json, summary.md and findings/*.pcg.
"""

from __future__ import annotations

import os

# One thread per worker: BLAS threads would multiply the workers' memory and fight over the cores.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import dataclasses  # noqa: E402
import faulthandler  # noqa: E402
import hashlib  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import multiprocessing  # noqa: E402
import multiprocessing.connection  # noqa: E402
import pathlib  # noqa: E402
import re  # noqa: E402
import resource  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402
import warnings  # noqa: E402
from collections.abc import Callable, Iterable, Iterator, Sequence  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from typing import Any, TextIO  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

import numpy as np  # noqa: E402
from fuzz_oracles import diagnostic_problems, output_problems  # noqa: E402
from fuzz_shrink import Steps, shrink_steps  # noqa: E402
from pcg_mutate import Case, Mutator, load_corpus  # noqa: E402

from proc3d import backends  # noqa: E402
from proc3d.diagnostics import PCGError, Source  # noqa: E402
from proc3d.driver import check_lowered, compile_lowered, lower_source  # noqa: E402
from proc3d.geometry.model import Model  # noqa: E402
from proc3d.ir.core import Program  # noqa: E402

DEFAULT_MEM_LIMIT = 3 * 1024**3
RECYCLE_RSS_KB = 1024 * 1024  # a worker grown past 1 GB is replaced (freed memory is not returned)
RECYCLE_CASES = 500


def phases() -> list[str]:
    """check, the parametric targets, the baked (evaluating) targets, then the live Model."""
    targets = [t for t in (backends.get(n) for n in backends.available()) if t is not None]
    ordered = sorted(targets, key=lambda t: (t.baked, t.name))
    return ["check", *(f"emit:{t.name}" for t in ordered), "model"]


# ── one phase, in a worker ─────────────────────────────────────────────────────────────────────


@dataclass
class Finding:
    kind: str
    key: str  # the dedupe key: kind, phase family, and the deepest proc3d frame or the oracle's words
    phase: str
    message: str
    frame: str = ""
    detail: str = ""


@dataclass
class Outcome:
    phase: str
    status: str  # ok | diagnostic | skipped | finding
    ms: float = 0.0
    codes: list[str] = field(default_factory=list)
    findings: list[Finding] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)


def _family(phase: str) -> str:
    # A bug in the evaluator shows in every baked target: one key for all of them.
    return phase.split(":")[0]


def _norm(message: str) -> str:
    """A message without its numbers and quoted values, so one bug is one key."""
    message = re.sub(r"'[^']*'|\"[^\"]*\"", "…", message)
    return re.sub(r"(?<!\w)\d+(\.\d+)?(e[-+]?\d+)?", "N", message)[:80]  # not inside a word: PCG020 stays


def deepest_proc3d_frame(tb: traceback.StackSummary | Sequence[tuple[str, int, str]]) -> str:
    frames = [(f[0], f[1], f[2]) for f in tb]
    for filename, line, func in reversed(frames):
        if "/proc3d/" in filename:
            return f"{filename[filename.rindex('/proc3d/') + 1 :]}:{line} in {func}"
    return ""


def _crash(phase: str, err: BaseException) -> Finding:
    tb = traceback.extract_tb(err.__traceback__)
    frame = deepest_proc3d_frame([(f.filename, f.lineno or 0, f.name) for f in tb])
    kind = "memory" if isinstance(err, MemoryError) else "crash"
    name = type(err).__name__
    key = f"{kind}:{name}:{_norm(str(err))}@{frame}"
    detail = "".join(traceback.format_exception(err)[-12:])
    return Finding(kind, key, phase, f"{name}: {str(err)[:300]}", frame, detail[-4000:])


def _problems(phase: str, problems: Iterable[tuple[str, str]]) -> list[Finding]:
    target = phase.split(":", 1)[-1]
    out = []
    for kind, detail in sorted(set(problems)):
        scope = target if kind != "bad-diagnostic" else "any"
        out.append(Finding(kind, f"{kind}:{scope}:{_norm(detail)}", phase, detail))
    return out


@dataclass
class _Warned:
    category: str
    message: str
    frame: str  # the deepest proc3d frame on the stack when it was issued
    where: str  # the file:line that issued it (numpy's, trimesh's or ours)


class _WarningLog:
    """Collects RuntimeWarnings (numpy's "invalid value", "overflow") with the stack that issued them."""

    def __init__(self) -> None:
        self.seen: list[_Warned] = []

    def showwarning(
        self,
        message: Warning | str,
        category: type[Warning],
        filename: str,
        lineno: int,
        file: TextIO | None = None,
        line: str | None = None,
    ) -> None:
        if not issubclass(category, RuntimeWarning):
            return
        stack = [(f.filename, f.lineno or 0, f.name) for f in traceback.extract_stack()]
        where = f"{filename.rsplit('/', 1)[-1]}:{lineno}"
        self.seen.append(_Warned(category.__name__, str(message), deepest_proc3d_frame(stack), where))

    def findings(self, phase: str) -> list[Finding]:
        out: dict[str, Finding] = {}
        for w in self.seen:
            key = f"numpy-warning:{_family(phase)}:{_norm(w.message)}@{w.frame}"
            message = f"{w.category}: {w.message} (issued at {w.where})"
            out.setdefault(key, Finding("numpy-warning", key, phase, message, w.frame))
        return list(out.values())


class CaseRun:
    """Runs the phases of one case in order, keeping what later phases need (the checked program)."""

    def __init__(self, text: str, name: str, sweep: int | None = None, tick: Callable[[], None] | None = None) -> None:
        self.source = Source(text, name)
        self.tick = tick or (lambda: None)  # a new timed step starts: the watchdog's clock restarts
        self.sweep = sweep  # how many parameters the model phase moves to their min and max (None: all)
        self.program: Program | None = None
        # The check phase lowers once for all the phases (Programs are immutable); each emit phase
        # counts that lowering's time, so its time is a whole compile's.
        self.lowered: Program | None = None
        self.lower_ms = 0.0
        self.lowers = True
        # A phase's time is the compiler's: the oracles' reading of the output (pxr parsing a
        # 16 MB stage) is not counted, and the model phase counts its slowest evaluation, since
        # each setting it tries is one live edit.
        self._oracle_s = 0.0
        self._slowest_ms: float | None = None

    def run(self, phase: str) -> Outcome:
        start = time.perf_counter()
        self._oracle_s, self._slowest_ms = 0.0, None
        log = _WarningLog()
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            warnings.showwarning = log.showwarning
            try:
                out = self._run(phase)
            except PCGError as err:
                out = Outcome(phase, "diagnostic", codes=list(err.codes))
                out.findings += self._diagnostics(phase, err)
            except (Exception, SystemExit) as err:  # every other exception is the finding
                out = Outcome(phase, "finding", findings=[_crash(phase, err)])
        out.findings += log.findings(phase)
        out.ms = (time.perf_counter() - start - self._oracle_s) * 1000
        if self._slowest_ms is not None:
            out.ms = self._slowest_ms
        if phase.startswith("emit:") and out.status != "skipped":
            out.ms += self.lower_ms
        if out.findings and out.status != "skipped":
            out.status = "finding" if out.status == "ok" else out.status
        return out

    def _diagnostics(self, phase: str, err: PCGError) -> list[Finding]:
        try:
            err.render()
        except Exception as bad:
            return [_crash(phase, bad)]
        return _problems(phase, diagnostic_problems(err.diagnostics, self.source, errors=True))

    def _run(self, phase: str) -> Outcome:
        if phase == "check":
            return self._check()
        if phase.startswith("emit:"):
            return self._emit(phase, phase.removeprefix("emit:"))
        if phase == "model":
            return self._model()
        raise ValueError(f"unknown phase {phase}")

    def _check(self) -> Outcome:
        start = time.perf_counter()
        try:
            self.lowered = lower_source(self.source)
        except PCGError:
            self.lowers = False  # every target lowers first: they would all say the same
            raise
        finally:
            self.lower_ms = (time.perf_counter() - start) * 1000
        self.program = check_lowered(self.lowered)
        out = Outcome("check", "ok")
        out.findings += _problems("check", diagnostic_problems(self.program.warnings, self.source, errors=False))
        return out

    def _emit(self, phase: str, target: str) -> Outcome:
        if not self.lowers:
            return Outcome(phase, "skipped")
        if self.lowered is None:  # a phase list without check (--phases)
            start = time.perf_counter()
            self.lowered = lower_source(self.source)
            self.lower_ms = (time.perf_counter() - start) * 1000
        program, result = compile_lowered(self.lowered, target)
        out = Outcome(phase, "ok", info={"bytes": len(result)})
        read = time.perf_counter()
        self.tick()
        out.findings += _problems(phase, output_problems(target, result))
        self._oracle_s += time.perf_counter() - read
        out.findings += _problems(phase, diagnostic_problems(program.warnings, self.source, errors=False))
        return out

    def _model(self) -> Outcome:
        if self.program is None:
            return Outcome("model", "skipped")
        out = Outcome("model", "ok")
        start = time.perf_counter()
        model = Model(self.program)
        out.info["default"] = self._mesh(model, out)
        slowest = time.perf_counter() - start
        for p in self.program.params[: self.sweep]:
            for value in (p.min, p.max):
                if value is None:
                    continue
                start = time.perf_counter()
                self.tick()
                try:
                    model.set(**{p.name: value})
                except PCGError as err:
                    out.findings += self._diagnostics("model", err)
                    continue
                self._mesh(model, out)
                slowest = max(slowest, time.perf_counter() - start)
        self._slowest_ms = slowest * 1000
        floats = [p for p in self.program.params if p.type.name == "float"]
        for bad in (math.nan, math.inf, -math.inf) if floats else ():
            try:
                model.set(**{floats[0].name: bad})
            except PCGError:
                continue
            out.findings += _problems("model", [("api-accepts-nonfinite", "Model.set takes NaN or infinity")])
            break
        return out

    def _mesh(self, model: Model, out: Outcome) -> str:
        try:
            mesh = model.mesh()
        except PCGError as err:
            out.codes += err.codes
            out.findings += self._diagnostics("model", err)
            return "diagnostic:" + ",".join(err.codes)
        if len(mesh.vertices) and not np.isfinite(mesh.vertices).all():
            out.findings += _problems("model", [("nonfinite-output", "Model.mesh() has non-finite vertices")])
        return "ok"


# ── workers ────────────────────────────────────────────────────────────────────────────────────


@dataclass
class Job:
    key: int  # the case index (or a shrink step's number)
    text: str
    name: str
    phases: list[str]
    sweep: int | None = None  # see CaseRun


@dataclass
class Done:
    job: Job
    outcomes: list[Outcome]
    rss_kb: int  # the case's peak resident memory (VmHWM, reset before each case)


def _vm_kb(field_name: str) -> int:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(field_name + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def _reset_peak() -> None:
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")  # resets VmHWM (Linux ≥ 4.0), so each case's peak is its own
    except OSError:
        pass


def _die_with_parent() -> None:
    # A worker deep in a computation never reads its pipe: let the kernel end it with the parent.
    try:
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _worker_main(conn: multiprocessing.connection.Connection, mem_limit: int, dump_path: str) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # ^C is the parent's to handle
    _die_with_parent()
    if mem_limit:
        resource.setrlimit(resource.RLIMIT_AS, (mem_limit, mem_limit))
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 1000))
    with open(dump_path, "w") as dump:
        faulthandler.enable(dump)  # a segfault's stack
        faulthandler.register(signal.SIGUSR1, dump, all_threads=False)  # a slow phase's stack, on request
        cases = 0
        while True:
            try:
                job: Job | None = conn.recv()
            except EOFError:
                return
            if job is None:
                return
            dump.seek(0)
            dump.truncate()
            _reset_peak()
            run = CaseRun(job.text, job.name, job.sweep, tick=lambda: conn.send(("tick",)))
            outcomes = []
            for phase in job.phases:
                conn.send(("phase", phase))
                outcome = run.run(phase)
                outcomes.append(outcome)
                conn.send(("outcome", outcome))
            cases += 1
            rss = _vm_kb("VmHWM")
            recycle = _vm_kb("VmRSS") > RECYCLE_RSS_KB or cases >= RECYCLE_CASES
            conn.send(("done", rss, recycle))
            if recycle:
                return


def _peak_of(pid: int | None) -> int:
    """Another process's VmHWM in kB (0 once it is gone)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            return next((int(ln.split()[1]) for ln in f if ln.startswith("VmHWM:")), 0)
    except (OSError, ValueError):
        return 0


def _stack_from_dump(path: pathlib.Path, offset: int = 0) -> tuple[str, str]:
    """(deepest proc3d frame, the stack text) from faulthandler's output written after `offset`."""
    try:
        with path.open("rb") as f:
            f.seek(offset)
            text = f.read().decode("utf-8", "replace")
    except OSError:
        return "", ""
    found = re.finditer(r'File "([^"]+)", line (\d+) in (\S+)', text)
    frames = [(m.group(1), int(m.group(2)), m.group(3)) for m in found]
    # faulthandler lists the most recent call first; the stack summary wants it last.
    return deepest_proc3d_frame(list(reversed(frames))), text[-4000:]


class Worker:
    def __init__(self, ctx: Any, slot: int, mem_limit: int, dump_dir: pathlib.Path) -> None:
        self.dump = dump_dir / f"worker-{slot}.stack"
        parent, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child, mem_limit, str(self.dump)), daemon=True)
        self.proc.start()
        child.close()
        self.conn: multiprocessing.connection.Connection = parent
        self.job: Job | None = None
        self.outcomes: list[Outcome] = []
        self.phase = ""
        self.phase_start = 0.0
        self.stack_taken = False  # the stack at the time limit, taken once per phase
        self.slow_stack: tuple[str, str] = ("", "")

    def start(self, job: Job) -> None:
        self.job, self.outcomes, self.phase = job, [], ""
        self.conn.send(job)

    def kill(self) -> None:
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join()
        self.conn.close()


class Pool:
    """Workers with a hard time limit per phase: a hung or exploding case is killed and recorded."""

    def __init__(self, jobs: int, time_limit: float, mem_limit: int, dump_dir: pathlib.Path) -> None:
        self.ctx = multiprocessing.get_context("fork")  # the workers inherit the parent's imports
        self.size, self.time_limit, self.mem_limit, self.dump_dir = jobs, time_limit, mem_limit, dump_dir
        dump_dir.mkdir(parents=True, exist_ok=True)
        self.workers = [self._spawn(i) for i in range(jobs)]

    def _spawn(self, slot: int) -> Worker:
        return Worker(self.ctx, slot, self.mem_limit, self.dump_dir)

    def close(self) -> None:
        for w in self.workers:
            if w.proc.is_alive() and w.job is None:
                with contextlib.suppress(OSError):
                    w.conn.send(None)
            w.kill()

    def idle(self) -> bool:
        return any(w.job is None for w in self.workers)

    def busy(self) -> bool:
        return any(w.job is not None for w in self.workers)

    def submit(self, job: Job) -> None:
        """Start a job on an idle worker (call only when idle() is true)."""
        slot = next(i for i, w in enumerate(self.workers) if w.job is None)
        self._start(slot, job)

    def wait(self) -> list[Done]:
        """Block until at least one running job finishes (or is killed); return those that did."""
        finished: list[Done] = []
        while not finished and self.busy():
            busy = [w for w in self.workers if w.job is not None]
            now = time.monotonic()
            wait = min(self._deadline(w) - now for w in busy)
            ready = multiprocessing.connection.wait([w.conn for w in busy], timeout=max(0.0, wait))
            for slot, w in enumerate(self.workers):
                if w.job is None:
                    continue
                done = self._receive(slot, w) if w.conn in ready else self._check_time(slot, w)
                if done is not None:
                    finished.append(done)
        return finished

    def map(self, jobs: Iterable[Job]) -> Iterator[Done]:
        """Run the jobs; yields each as it finishes (not in order)."""
        todo = iter(jobs)
        more = True
        while more or self.busy():
            while more and self.idle():
                job = next(todo, None)
                if job is None:
                    more = False
                else:
                    self.submit(job)
            yield from self.wait()

    def _start(self, slot: int, job: Job) -> None:
        w = self.workers[slot]
        try:
            w.start(job)
        except OSError:  # the worker went away between cases
            w.kill()
            self.workers[slot] = w = self._spawn(slot)
            w.start(job)
        w.phase_start = time.monotonic()

    def _deadline(self, w: Worker) -> float:
        limit = self.time_limit if not w.stack_taken else 2 * self.time_limit
        return w.phase_start + limit

    def _receive(self, slot: int, w: Worker) -> Done | None:
        assert w.job is not None
        while w.conn.poll():
            try:
                msg = w.conn.recv()
            except (EOFError, OSError):
                return self._lost(slot, w, "died")
            if msg[0] == "phase":
                w.phase, w.phase_start, w.stack_taken = msg[1], time.monotonic(), False
            elif msg[0] == "tick":  # the phase's next timed step (an oracle, one more setting)
                w.phase_start, w.stack_taken = time.monotonic(), False
            elif msg[0] == "outcome":
                outcome: Outcome = msg[1]
                if outcome.ms > self.time_limit * 1000:
                    frame, stack = w.slow_stack if w.stack_taken else ("", "")
                    outcome.findings.append(_overtime("slow", outcome.phase, outcome.ms, frame, stack))
                    outcome.status = "finding" if outcome.status in ("ok", "skipped") else outcome.status
                w.outcomes.append(outcome)
            elif msg[0] == "done":
                done = Done(w.job, w.outcomes, msg[1])
                w.job = None
                if msg[2]:  # the worker recycles itself
                    w.kill()
                    self.workers[slot] = self._spawn(slot)
                return done
        if not w.proc.is_alive() and not w.conn.poll():
            return self._lost(slot, w, "died")
        return None

    def _check_time(self, slot: int, w: Worker) -> Done | None:
        if time.monotonic() < self._deadline(w):
            return None
        if not w.stack_taken:
            # At the limit: take the stack (where the time goes) and give it as long again.
            w.slow_stack = self._stack(w)
            w.stack_taken = True
            return None
        return self._lost(slot, w, "timeout")

    def _stack(self, w: Worker) -> tuple[str, str]:
        offset = w.dump.stat().st_size if w.dump.exists() else 0
        try:
            os.kill(w.proc.pid or 0, signal.SIGUSR1)
        except OSError:
            return "", ""
        time.sleep(0.2)
        return _stack_from_dump(w.dump, offset)

    def _lost(self, slot: int, w: Worker, why: str) -> Done:
        """The worker was killed (timeout) or died: record the phase it was in, start a new worker."""
        assert w.job is not None
        job, outcomes, phase = w.job, list(w.outcomes), w.phase or w.job.phases[0]
        rss = _peak_of(w.proc.pid)  # a case killed while growing is still the worst case by memory
        if why == "timeout":
            frame, stack = w.slow_stack
            finding = _overtime("timeout", phase, 2 * self.time_limit * 1000, frame, stack)
        else:
            w.proc.join(timeout=5)
            code = w.proc.exitcode
            frame, stack = _stack_from_dump(w.dump)
            how = f"signal {signal.Signals(-code).name}" if code is not None and code < 0 else f"exit {code}"
            key = f"died:{_family(phase)}:{how}@{frame}"
            finding = Finding("died", key, phase, f"the worker died ({how})", frame, stack)
        w.kill()
        self.workers[slot] = self._spawn(slot)
        outcomes.append(Outcome(phase, "finding", findings=[finding]))
        done_phases = {o.phase for o in outcomes}
        outcomes += [Outcome(p, "skipped") for p in job.phases if p not in done_phases]
        return Done(job, outcomes, rss)


def _overtime(kind: str, phase: str, ms: float, frame: str, stack: str) -> Finding:
    # A hang has a place (the frame it was stuck in); slowness mostly means a big program on a busy
    # machine, wherever the stack happened to be at the limit: one key per phase family.
    key = f"{kind}:{_family(phase)}@{frame}" if kind == "timeout" else f"{kind}:{_family(phase)}"
    verb = "was killed after" if kind == "timeout" else "took"
    return Finding(kind, key, phase, f"{phase} {verb} {ms / 1000:.1f} s", frame, stack)


# ── cross-phase checks ─────────────────────────────────────────────────────────────────────────


def cross_checks(outcomes: Sequence[Outcome]) -> list[Finding]:
    """The live Model and the STL target see the same program at the same values: same verdict."""
    by = {o.phase: o for o in outcomes}
    model, stl = by.get("model"), by.get("emit:stl")
    if model is None or stl is None or "default" not in model.info or stl.status == "skipped":
        return []
    m_ok = model.info["default"] == "ok"
    if any(f.kind in ("crash", "memory", "timeout", "died") for f in stl.findings):
        return []
    s_ok = stl.status in ("ok", "finding")
    budget = "PCG400" in model.info["default"] or "PCG400" in stl.codes
    if m_ok == s_ok or budget:
        return []
    says = {True: "succeeds", False: "refuses"}
    verdict = f"Model.mesh() {says[m_ok]} where the STL target {says[s_ok]}"
    return [Finding("disagree", f"disagree:model-vs-stl:{m_ok}", "model", verdict)]


# ── shrinking ──────────────────────────────────────────────────────────────────────────────────


def _reproduces(done: Done, key: str) -> bool:
    found = [f for o in done.outcomes for f in o.findings] + cross_checks(done.outcomes)
    return any(f.key == key for f in found)


def shrink_all(
    pool: Pool,
    todo: Sequence[tuple[str, str, str, str]],
    seconds: Callable[[str], float],
    on_done: Callable[[str, tuple[str, str, int]], None] = lambda key, result: None,
) -> dict[str, tuple[str, str, int]]:
    """Shrink each (key, text, name, phase) to a minimal case, one finding per worker at a time.

    `on_done(key, (text, name, tests))` is called as each one finishes (so an interrupted run keeps them)."""
    results: dict[str, tuple[str, str, int]] = {}
    waiting = list(reversed(todo))
    running: dict[int, tuple[str, list[str], Steps]] = {}  # job key -> (finding key, phases, steps)
    ids = iter(range(1, 1 << 62))

    def advance(key: str, needed: list[str], steps: Steps, verdict: bool | None) -> None:
        try:
            text, name = next(steps) if verdict is None else steps.send(verdict)
        except StopIteration as stop:
            results[key] = stop.value
            on_done(key, stop.value)
            return
        job = Job(next(ids), text, name, needed)
        running[job.key] = (key, needed, steps)
        pool.submit(job)

    while waiting or running:
        while waiting and pool.idle():
            key, text, name, phase = waiting.pop()
            print(f"shrinking {_slug(key)} ({len(text)} chars): {key[:100]}", file=sys.stderr)
            needed = ["check", phase] if phase == "model" else [phase]
            advance(key, needed, shrink_steps(text, name, seconds(key)), None)
        for done in pool.wait():
            key, needed, steps = running.pop(done.job.key)
            advance(key, needed, steps, _reproduces(done, key))
    return results


# ── the run ────────────────────────────────────────────────────────────────────────────────────


@dataclass
class Tally:
    cases: int = 0
    phase_runs: int = 0
    statuses: dict[str, int] = field(default_factory=dict)
    kinds: dict[str, int] = field(default_factory=dict)
    distinct: dict[str, dict[str, Any]] = field(default_factory=dict)
    worst_rss: dict[str, Any] = field(default_factory=dict)
    slowest: dict[str, dict[str, Any]] = field(default_factory=dict)
    over_time: int = 0

    def add(self, row: dict[str, Any]) -> None:
        self.cases += 1
        self.phase_runs += row["phase_runs"]
        for status, n in row["statuses"].items():
            self.statuses[status] = self.statuses.get(status, 0) + n
        if row["rss_kb"] > self.worst_rss.get("rss_kb", -1):
            self.worst_rss = {"index": row["i"], "rss_kb": row["rss_kb"], "ops": row["ops"]}
        for family, ms in row["max_ms"].items():
            if ms > self.slowest.get(family, {}).get("ms", -1):
                self.slowest[family] = {"index": row["i"], "ms": round(ms, 1), "ops": row["ops"]}
        if any(f["kind"] in ("slow", "timeout") for f in row["findings"]):
            self.over_time += 1
        for f in row["findings"]:
            self.kinds[f["kind"]] = self.kinds.get(f["kind"], 0) + 1
            d = self.distinct.setdefault(f["key"], {**f, "count": 0, "cases": 0, "index": row["i"], "len": row["len"]})
            d["count"] += 1
            if row["len"] < d["len"]:
                d.update(index=row["i"], len=row["len"], phase=f["phase"], message=f["message"])
        for key in {f["key"] for f in row["findings"]}:
            self.distinct[key]["cases"] += 1


def _row(i: int, case: Case, done: Done) -> dict[str, Any]:
    findings = [f for o in done.outcomes for f in o.findings] + cross_checks(done.outcomes)
    statuses: dict[str, int] = {}
    max_ms: dict[str, float] = {}
    for o in done.outcomes:
        statuses[o.status] = statuses.get(o.status, 0) + 1
        if o.status != "skipped":
            max_ms[o.phase] = max(max_ms.get(o.phase, 0.0), o.ms)
    return {
        "i": i,
        "ops": list(case.ops),
        "len": len(case.text),
        "rss_kb": done.rss_kb,
        "phase_runs": sum(o.status != "skipped" for o in done.outcomes),
        "statuses": statuses,
        "max_ms": max_ms,
        "findings": [dataclasses.asdict(f) for f in findings],
    }


def _progress(tally: Tally, total: int, started: float, new: int, last: list[float]) -> None:
    now = time.monotonic()
    if now - last[0] < (2 if sys.stderr.isatty() else 30) and tally.cases < total:
        return
    last[0] = now
    rate = new / max(now - started, 1e-9)
    eta = (total - tally.cases) / rate if rate else 0
    line = (
        f"[{tally.cases}/{total}] {rate:.1f} cases/s  findings {sum(tally.kinds.values())} "
        f"({len(tally.distinct)} distinct)  over-time {tally.over_time}  ETA {eta / 60:.0f} min"
    )
    print(("\r" if sys.stderr.isatty() else "") + line, end="" if sys.stderr.isatty() else "\n", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    out = pathlib.Path(args.out)
    (out / "findings").mkdir(parents=True, exist_ok=True)
    results = out / "results.jsonl"
    # Case i of a seed is the same only for the same mutator and corpus: a resumed run must match.
    identity = {"seed": args.seed, "mutator": _mutator_version()}
    stamp = out / "run.json"
    if stamp.exists() and json.loads(stamp.read_text()) != identity:
        print(f"{out} holds a run of another seed or mutator version ({stamp}); use a new --out", file=sys.stderr)
        return 2
    stamp.write_text(json.dumps(identity) + "\n")
    valid, errors = load_corpus(ROOT)
    mutator = Mutator(valid, errors)
    tally, done_before = Tally(), set()
    if results.exists():
        for line in results.read_text().splitlines():
            try:
                row = json.loads(line)
            except ValueError:
                continue  # the last line of a run that was killed mid-write
            if args.start <= row["i"] < args.start + args.count and row["i"] not in done_before:
                done_before.add(row["i"])
                tally.add(row)
    todo = [] if args.summary_only else [i for i in range(args.start, args.start + args.count) if i not in done_before]
    all_phases = phases() if not args.phases else args.phases.split(",")
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))  # so the workers are stopped
    pool = Pool(args.jobs, args.time_limit, args.mem_limit, out / "stacks")
    started, last = time.monotonic(), [0.0]
    cases: dict[int, Case] = {}

    lo, _, hi = (args.sizes or "0:").partition(":")
    low, high = int(lo or 0), int(hi) if hi else sys.maxsize

    def jobs() -> Iterator[Job]:
        for i in todo:
            case = mutator.case(args.seed, i)
            if not low <= len(case.text) <= high:
                continue  # --sizes: only the cases of a band of lengths (a changed source limit)
            cases[i] = case
            yield Job(i, case.text, case.name, all_phases)

    try:
        with results.open("a") as sink:
            for new, done in enumerate(pool.map(jobs()), 1):
                case = cases.pop(done.job.key)
                row = _row(done.job.key, case, done)
                sink.write(json.dumps(row) + "\n")
                sink.flush()
                tally.add(row)
                _progress(tally, args.count, started, new, last)
        elapsed = time.monotonic() - started
        if sys.stderr.isatty():
            print(file=sys.stderr)
        shrunk = _shrink_findings(pool, mutator, args, tally, out, shrink=not (args.no_shrink or args.summary_only))
    finally:
        pool.close()
    summary = _summary(args, tally, elapsed, len(todo), shrunk)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "summary.md").write_text(_markdown(summary))
    print(_markdown(summary))
    return 1 if summary["distinct_findings"] else 0


def _mutator_version() -> str:
    """A hash of the mutator and the corpus it draws from: what makes case i of a seed what it is."""
    h = hashlib.sha1((ROOT / "tools" / "pcg_mutate.py").read_bytes())
    for seeds in load_corpus(ROOT):
        for text in seeds:
            h.update(text.encode())
    return h.hexdigest()[:12]


def _slug(key: str) -> str:
    kind = key.split(":", 1)[0]
    return f"{kind}-{hashlib.sha1(key.encode()).hexdigest()[:10]}"


def _shrink_findings(
    pool: Pool, mutator: Mutator, args: argparse.Namespace, tally: Tally, out: pathlib.Path, shrink: bool
) -> dict[str, Any]:
    shrunk: dict[str, Any] = {}
    todo = []
    for key, d in sorted(tally.distinct.items(), key=lambda kv: kv[1]["len"]):
        meta = out / "findings" / f"{_slug(key)}.json"
        if meta.exists() and json.loads(meta.read_text()).get("index") == d["index"]:
            shrunk[key] = json.loads(meta.read_text())  # shrunk by an earlier (resumed) run
            continue
        if not shrink:
            continue
        case = mutator.case(args.seed, d["index"])
        todo.append((key, case.text, case.name, d["phase"]))

    def seconds(key: str) -> float:
        slow = key.startswith(("slow:", "timeout:"))
        return float(args.shrink_seconds * (2 if slow else 1))

    def save(key: str, result: tuple[str, str, int]) -> None:
        text, name, tests = result
        slug = _slug(key)
        (out / "findings" / f"{slug}.pcg").write_text(text, encoding="utf-8")
        index = tally.distinct[key]["index"]
        info = {"key": key, "index": index, "name": name, "text": text, "tests": tests, "file": f"{slug}.pcg"}
        (out / "findings" / f"{slug}.json").write_text(json.dumps(info, indent=2) + "\n")
        shrunk[key] = info

    shrink_all(pool, todo, seconds, save)
    return shrunk


def _summary(
    args: argparse.Namespace, tally: Tally, elapsed: float, new: int, shrunk: dict[str, Any]
) -> dict[str, Any]:
    findings = []
    for key, d in sorted(tally.distinct.items(), key=lambda kv: (kv[1]["kind"], kv[0])):
        s = shrunk.get(key, {})
        findings.append(
            {
                "key": key,
                "kind": d["kind"],
                "phase": d["phase"],
                "message": d["message"],
                "frame": d["frame"],
                "phases_hit": d["count"],
                "cases_hit": d["cases"],
                "example_index": d["index"],
                "minimal_input": s.get("text"),
                "minimal_name": s.get("name"),
                "file": s.get("file"),
                "detail": d["detail"][-1500:],
            }
        )
    return {
        "seed": args.seed,
        "start": args.start,
        "count": args.count,
        "cases": tally.cases,
        "phase_runs": tally.phase_runs,
        "elapsed_s_this_run": round(elapsed, 1),
        "cases_per_s_this_run": round(new / elapsed, 2) if elapsed and new else None,
        "jobs": args.jobs,
        "time_limit_s": args.time_limit,
        "mem_limit_bytes": args.mem_limit,
        "statuses": tally.statuses,
        "findings_by_kind": tally.kinds,
        "over_time_cases": tally.over_time,
        "worst_case_by_memory": tally.worst_rss,
        "slowest_case_by_phase": tally.slowest,
        "distinct_findings": findings,
    }


def _markdown(s: dict[str, Any]) -> str:
    rss = s["worst_case_by_memory"]
    slowest = ", ".join(
        f"{phase} {v['ms'] / 1000:.2f} s (case {v['index']})" for phase, v in sorted(s["slowest_case_by_phase"].items())
    )
    lines = [
        f"# Fuzz run: seed {s['seed']}, cases {s['start']}–{s['start'] + s['count'] - 1}",
        "",
        f"- cases: {s['cases']:,}; phase runs: {s['phase_runs']:,} ({s['jobs']} workers, "
        f"{s['cases_per_s_this_run'] or '–'} cases/s in this run)",
        f"- phase statuses: {', '.join(f'{k} {v:,}' for k, v in sorted(s['statuses'].items()))}",
        f"- cases over the {s['time_limit_s']} s limit in some phase: {s['over_time_cases']}",
        f"- peak memory of one case: {rss.get('rss_kb', 0) / 1024:.0f} MB (case {rss.get('index')}, {rss.get('ops')})",
        f"- slowest case of each phase: {slowest}",
        f"- findings: {', '.join(f'{k} {v}' for k, v in sorted(s['findings_by_kind'].items())) or 'none'}",
        "",
        f"## Distinct findings: {len(s['distinct_findings'])}",
        "",
    ]
    for f in s["distinct_findings"]:
        lines += [
            f"### {f['kind']}: {f['message'][:160]}",
            "",
            f"- key: `{f['key'][:200]}`",
            f"- phase: {f['phase']}; frame: {f['frame'] or '–'}",
            f"- hit in {f['cases_hit']} cases (e.g. case {f['example_index']})",
        ]
        if f["minimal_input"] is not None:
            shown = f["minimal_input"] if len(f["minimal_input"]) < 1500 else f["minimal_input"][:1500] + "…"
            name = f" (file name {f['minimal_name']!r})" if f["minimal_name"] != "fuzz.pcg" else ""
            lines += [f"- minimal input{name}:", "", "```pcg", shown.rstrip("\n"), "```"]
        lines.append("")
    return "\n".join(lines)


def replay(path: str, name: str | None) -> int:
    """One file through every phase in this process (no time or memory limit): for debugging."""
    text = pathlib.Path(path).read_text(encoding="utf-8")
    case = CaseRun(text, name or pathlib.Path(path).name)
    outcomes = []
    for phase in phases():
        o = case.run(phase)
        outcomes.append(o)
        print(f"{phase:14} {o.status:10} {o.ms:8.1f} ms  {' '.join(o.codes)}")
        for f in o.findings:
            print(f"    {f.kind}: {f.message}  [{f.frame}]")
    for f in cross_checks(outcomes):
        print(f"    {f.kind}: {f.message}")
    return 1 if any(o.findings for o in outcomes) else 0


def _bytes(text: str) -> int:
    m = re.fullmatch(r"(\d+(?:\.\d+)?)\s*([kmg]?)b?", text.strip().lower())
    if not m:
        raise argparse.ArgumentTypeError(f"not a size: {text!r} (say 3GB, 512MB or a number of bytes)")
    return int(float(m.group(1)) * 1024 ** " kmg".index(m.group(2) or " "))


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--count", type=int, default=1000, help="cases to run (default 1000)")
    ap.add_argument("--start", type=int, default=0, help="index of the first case (to shard a run)")
    ap.add_argument("--seed", type=int, default=1, help="the run's seed; case i of a seed is always the same")
    ap.add_argument("-j", "--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--time-limit", type=float, default=2.0, help="seconds per phase before a case is over time")
    ap.add_argument("--mem-limit", type=_bytes, default=DEFAULT_MEM_LIMIT, help="address space per worker (3GB)")
    ap.add_argument("--out", default="fuzz-out", help="folder for results.jsonl, summaries and findings")
    ap.add_argument(
        "--sizes", default="", metavar="MIN:MAX", help="run only the cases of MIN to MAX characters (re-run a band)"
    )
    ap.add_argument("--phases", default="", help="comma-separated phases (default: check, every emit:TARGET, model)")
    ap.add_argument("--no-shrink", action="store_true", help="do not shrink the findings at the end")
    ap.add_argument("--summary-only", action="store_true", help="run nothing: summarize what --out holds")
    ap.add_argument("--shrink-seconds", type=float, default=30.0, help="time to shrink each distinct finding")
    ap.add_argument("--replay", metavar="FILE", help="run one .pcg file through every phase here, and stop")
    ap.add_argument("--name", help="with --replay: the file name to compile it under")
    args = ap.parse_args(argv)
    if args.replay:
        return replay(args.replay, args.name)
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
