"""Train a LoRA adapter in the fine-tuning environment and convert it to GGUF: `pcgc finetune`'s work.

The training itself runs in tools/finetune_env.sh's python (torch, transformers, peft, trl), as
proc3d/finetune_runner.py, which reports JSON events on stdout. This side checks the data, writes
the runner's spec, shows progress, turns the runner's failures into diagnostics, and writes the
card. The output folder:
- adapter/: the peft adapter (safetensors), adapter.gguf: the same for llama.cpp (`--lora`);
- training.json and card.md: data, settings, steps, time, the loss at every step, the command;
- loss.png: the loss curve (matplotlib, where installed);
- data/: the records trained on and held out; checkpoints/: the trainer's, for resuming.
The adapter and its GGUF file are renamed into place whole; a run stopped before that leaves the
checkpoints, and the same command resumes from the last one.
"""

from __future__ import annotations

import hashlib
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

from proc3d.diagnostics import Diagnostic, PCGError
from proc3d.finetune.data import Records
from proc3d.llm.local import die_with_parent
from proc3d.output import write_output

_ROOT = pathlib.Path(__file__).resolve().parent.parent
RUNNER = _ROOT / "finetune_runner.py"


@dataclass(frozen=True)
class Settings:
    base: str  # a GGUF file or a Hugging Face model folder
    epochs: float = 3.0
    max_steps: int = 0  # 0: as many as the epochs make
    learning_rate: float = 1e-3
    warmup_steps: int = 0
    rank: int = 16
    alpha: int = 32
    dropout: float = 0.05
    batch: int = 1
    grad_accum: int = 4
    max_length: int = 1024
    device: str = "cpu"
    load_in_4bit: bool = False
    seed: int = 0
    save_steps: int = 25


@dataclass
class Outcome:
    steps: int
    seconds: float
    losses: list[tuple[int, float]]
    held_out: list[tuple[int, float]]
    interrupted: bool = False
    training_seconds: float | None = None  # the steps' time over every run that made it (resumes included)


def finetune_python() -> str:
    """The fine-tuning environment's python, set up on first use (tools/finetune_env.sh);
    PROC3D_FINETUNE_PYTHON names another python with the same packages and a llama.cpp/ folder."""
    from proc3d.environments import EnvironmentUnavailableError, environment_python

    env_python = os.environ.get("PROC3D_FINETUNE_PYTHON")
    if env_python and not os.access(env_python, os.X_OK):
        raise unavailable(f"PROC3D_FINETUNE_PYTHON is {env_python}, which is not an executable python")
    if not env_python:
        note = "note: setting up the fine-tuning environment (torch, transformers, peft, trl) if needed"
        print(note, file=sys.stderr)
    try:
        return environment_python("PROC3D_FINETUNE_PYTHON", "finetune_env.sh")
    except EnvironmentUnavailableError as err:
        raise unavailable(str(err)) from None


def converter(python: str) -> pathlib.Path:
    return pathlib.Path(os.path.abspath(python)).parent.parent / "llama.cpp" / "convert_lora_to_gguf.py"


def unavailable(why: str) -> PCGError:
    return PCGError(
        [
            Diagnostic(
                "PCG617",
                f"the fine-tuning environment is not available: {why}",
                None,
                "run `make finetune-env` (tools/finetune_env.sh), or set PROC3D_FINETUNE_PYTHON",
            )
        ]
    )


def base_folder(base: str) -> str:
    """Where the base's Hugging Face folder goes when the base is a GGUF file: saved once per file
    content in the cache, shared by every run (the dequantization takes a minute)."""
    if os.path.isdir(base):
        return base
    digest = hashlib.sha256()
    with open(base, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    cache = os.environ.get("PROC3D_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "proc3d"
    )
    return os.path.join(cache, "finetune-base", digest.hexdigest()[:16])


def spec(settings: Settings, out: pathlib.Path, python: str, held_out: bool) -> dict[str, Any]:
    """What finetune_runner.py reads (its docstring lists the fields)."""
    return {
        **asdict(settings),
        "base": os.path.abspath(settings.base),
        "base_folder": base_folder(os.path.abspath(settings.base)),
        "train": str(out / "data" / "train.jsonl"),
        "eval": str(out / "data" / "held_out.jsonl") if held_out else None,
        "eval_steps": max(1, settings.save_steps),
        "checkpoints": str(out / "checkpoints"),
        "adapter": str(out / "adapter"),
        "gguf": str(out / "adapter.gguf"),
        "converter": str(converter(python)),
    }


def prepare(out: pathlib.Path, settings: Settings, train: Records, held_out: Records | None, restart: bool) -> None:
    """The data folder, and the checkpoints of an earlier run: kept to resume when that run had the
    same data and settings, else cleared (with a notice)."""
    # How long to train is not part of what a checkpoint must match: a stopped run can be finished
    # at the step it reached (--steps N) or extended. The rest shapes the weights.
    shaping = {k: v for k, v in asdict(settings).items() if k not in ("epochs", "max_steps", "save_steps")}
    run = {"data": train.digest, "held_out": held_out.digest if held_out else None, "settings": shaping}
    marker = out / "checkpoints" / "run.json"
    if marker.exists() and not restart:
        try:
            same = json.loads(marker.read_text(encoding="utf-8")) == json.loads(json.dumps(run))
        except (OSError, json.JSONDecodeError):
            same = False
        if not same:
            print(f"note: {out}/checkpoints is from a run with other data or settings: starting anew", file=sys.stderr)
            restart = True
    if restart:
        shutil.rmtree(out / "checkpoints", ignore_errors=True)
    (out / "checkpoints").mkdir(parents=True, exist_ok=True)
    write_output(str(marker), json.dumps(run, sort_keys=True) + "\n")
    (out / "data").mkdir(exist_ok=True)
    write_output(str(out / "data" / "train.jsonl"), train.jsonl())
    if held_out is not None:
        write_output(str(out / "data" / "held_out.jsonl"), held_out.jsonl())


def run(
    settings: Settings,
    out: pathlib.Path,
    train: Records,
    held_out: Records | None,
    restart: bool = False,
    on_event: Callable[[dict[str, Any]], None] | None = None,
) -> Outcome:
    """Train, convert, and return what happened; PCGError for what the runner reports."""
    python = finetune_python()
    out.mkdir(parents=True, exist_ok=True)
    prepare(out, settings, train, held_out, restart)
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False, dir=out) as f:
        json.dump(spec(settings, out, python, held_out is not None), f, indent=1)
        spec_path = f.name
    log_path = out / "train.log"
    losses: list[tuple[int, float]] = []
    evals: list[tuple[int, float]] = []
    error: dict[str, Any] | None = None
    done: dict[str, Any] | None = None
    training: float | None = None
    interrupted: dict[str, Any] | None = None
    started = time.monotonic()
    env = {**os.environ, "TOKENIZERS_PARALLELISM": "false", "HF_HUB_OFFLINE": "1", "TRANSFORMERS_OFFLINE": "1"}
    try:
        with open(log_path, "w", encoding="utf-8") as log:
            proc = subprocess.Popen(
                [python, str(RUNNER), spec_path],
                stdout=subprocess.PIPE,
                stderr=log,
                stdin=subprocess.DEVNULL,
                text=True,
                env=env,
                # Its own session: a Ctrl+C reaches pcgc alone, which passes exactly one SIGINT on
                # (the runner stops at the end of its step, with a checkpoint); and it dies with pcgc.
                start_new_session=True,
                preexec_fn=die_with_parent,
            )
            assert proc.stdout is not None
            try:
                for line in proc.stdout:
                    try:
                        event = json.loads(line)
                    except json.JSONDecodeError:
                        continue
                    if not isinstance(event, dict):
                        continue
                    kind = event.get("event")
                    if kind == "log":
                        losses.append((int(event["step"]), float(event["loss"])))
                    elif kind == "eval":
                        evals.append((int(event["step"]), float(event["loss"])))
                    elif kind == "history":  # the whole curve, the steps before a resume included
                        losses = [(int(a), float(b)) for a, b in event["loss"]]
                        evals = [(int(a), float(b)) for a, b in event["eval"]]
                    elif kind == "error":
                        error = event
                    elif kind == "done":
                        done = event
                    elif kind == "seconds":
                        training = float(event["seconds"])
                    elif kind == "interrupted":
                        interrupted = event
                    if on_event is not None:
                        on_event(event)
                status = proc.wait()
            except KeyboardInterrupt:
                # The runner finishes its step, saves a checkpoint and exits; a second Ctrl+C stops it
                # at once (the checkpoint before stays).
                proc.send_signal(signal.SIGINT)
                try:
                    for line in proc.stdout:
                        if '"interrupted"' in line:
                            interrupted = json.loads(line)
                    proc.wait()
                except KeyboardInterrupt:
                    proc.kill()
                    proc.wait()
                status = 130
    finally:
        os.unlink(spec_path)
    seconds = time.monotonic() - started
    if interrupted is not None or status == 130 or status == -signal.SIGINT:
        step = interrupted.get("step") if interrupted else None
        return Outcome(int(step or (losses[-1][0] if losses else 0)), seconds, losses, evals, interrupted=True)
    if error is not None:
        raise runner_error(error, settings)
    if status != 0 or done is None:
        raise crashed(status, log_path)
    return Outcome(int(done["steps"]), seconds, losses, evals, training_seconds=training)


def runner_error(event: dict[str, Any], settings: Settings) -> PCGError:
    message = str(event.get("message", ""))
    if event.get("kind") == "base":
        return PCGError(
            [
                Diagnostic(
                    "PCG614",
                    f"the base model {settings.base} cannot be loaded: {message}",
                    None,
                    "--base takes a GGUF file (as llama.cpp writes them) or a Hugging Face model folder "
                    "(config.json, the tokenizer and the weights)",
                )
            ]
        )
    if event.get("kind") == "memory":
        return out_of_memory(message)
    if event.get("kind") == "long":
        return PCGError(
            [
                Diagnostic(
                    "PCG613",
                    f"no training record fits: {message}",
                    None,
                    "raise --max-length (records longer are left out rather than cut)",
                )
            ]
        )
    return PCGError(
        [Diagnostic("PCG617", f"the fine-tuning run failed: {message}", None, "see train.log in the output folder")]
    )


def interrupted(step: int, out: pathlib.Path) -> Diagnostic:
    return Diagnostic(
        "PCG616",
        f"training interrupted at step {step}; its checkpoint is in {out}/checkpoints",
        None,
        "run the same command again to resume from it (--restart starts anew)",
    )


def out_of_memory(message: str) -> PCGError:
    return PCGError(
        [
            Diagnostic(
                "PCG615",
                f"training ran out of memory: {message}",
                None,
                "use a smaller --batch or --max-length (the checkpoints are kept: the same command resumes), "
                "or --load-in-4bit --device cuda on a GPU",
            )
        ]
    )


def crashed(status: int, log_path: pathlib.Path) -> PCGError:
    if status == -signal.SIGKILL:  # Linux's out-of-memory killer sends SIGKILL
        return out_of_memory("the training process was killed (SIGKILL), as the system does when memory runs out")
    tail = log_path.read_text(encoding="utf-8", errors="replace").strip().splitlines()[-8:]
    how = f"was killed by signal {-status}" if status < 0 else f"exited with status {status}"
    return PCGError(
        [
            Diagnostic(
                "PCG617",
                f"the fine-tuning run {how}",
                None,
                f"the full log is {log_path}",
                notes=tuple(f"log: {line}" for line in tail),
            )
        ]
    )
