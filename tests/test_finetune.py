"""`pcgc finetune`: the records it takes, the errors it gives, and one real run: a LoRA adapter for the
embedded SmolLM2-135M, trained a few steps on the CPU (interrupted once and resumed), converted to
GGUF by llama.cpp's converter, served by the embedded llama.cpp server, and compared with the base
model under free decoding. Scoped decoding is never used here: under it everything compiles by
construction, so it could not tell the adapter from the base."""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

import pytest
from conftest import ROOT, default_signals

from proc3d.diagnostics import PCGError, Source
from proc3d.finetune import data
from proc3d.lang.parser import parse_source
from proc3d.llm import prompt

PCGC = [sys.executable, "-m", "proc3d.cli"]

# Short programs, one per instruction: the tiny training set. The held-out records are other
# settings of the same shapes, never trained on.
PROGRAMS = {
    "a cube": "out cube()\n",
    "a ball": "in r = 0.5 [0.1, 2]\nout uv_sphere(radius=r) |> T(0, 0, r)\n",
    "a tall cylinder": "in h = 2.0 [0.5, 4]\nout cylinder(radius=0.2, depth=h) |> T(0, 0, h / 2)\n",
    "a flat board": "in w = 1.5 [0.5, 3]\nout cube(size=(w, 0.3, 0.02)) |> T(0, 0, 0.01)\n",
    "a cone": "in h = 1.0 [0.2, 3]\nout cone(radius_bottom=0.4, depth=h) |> T(0, 0, h / 2)\n",
    "a table": (
        "in w = 1.2 [0.5, 2]\ntop = cube(size=(w, 0.8, 0.05)) |> T(0, 0, 0.75)\n"
        "leg = cylinder(radius=0.04, depth=0.75) |> T(0, 0, 0.375)\nout join(top, leg)\n"
    ),
}
HELD_OUT = {
    "a big ball": "in r = 1.5 [0.1, 2]\nout uv_sphere(radius=r) |> T(0, 0, r)\n",
    "a short cylinder": "in h = 0.6 [0.5, 4]\nout cylinder(radius=0.2, depth=h) |> T(0, 0, h / 2)\n",
}
# The prompts the two models answer under free decoding: trained ones and new ones.
ASKED = ["a ball", "a cone", "a table", "a wide box", "a lamp"]


def chat_line(instruction: str, program: str) -> str:
    return json.dumps(
        {
            "id": instruction,
            "messages": [
                {"role": "system", "content": prompt.INTRO},
                {"role": "user", "content": instruction},
                {"role": "assistant", "content": program},
            ],
        }
    )


def write_records(path: pathlib.Path, programs: dict[str, str], extra: tuple[str, ...] = ()) -> pathlib.Path:
    path.write_text("\n".join([*(chat_line(k, v) for k, v in programs.items()), *extra]) + "\n", encoding="utf-8")
    return path


def pcgc(*args: str, env: dict[str, str] | None = None, timeout: float = 900) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*PCGC, *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT, env=env, preexec_fn=default_signals
    )


# ── the records ──────────────────────────────────────────────────────────────────────────────


def test_good_records_become_prompt_and_completion(tmp_path: pathlib.Path) -> None:
    records = data.read(str(write_records(tmp_path / "train.jsonl", PROGRAMS)))
    assert not records.skipped
    assert len(records.rows) == len(PROGRAMS)
    first = records.rows[0]
    assert [m["role"] for m in first["prompt"]] == ["system", "user"]
    assert first["prompt"][1]["content"] == "a cube"
    assert first["completion"] == [{"role": "assistant", "content": "out cube()\n"}]
    # The digest names the rows: resuming checks it, so another file gives another one.
    other = data.read(str(write_records(tmp_path / "other.jsonl", HELD_OUT)))
    assert records.digest != other.digest


def test_bad_lines_are_reported_with_their_line_and_skipped(tmp_path: pathlib.Path) -> None:
    bad = (
        "not json",
        json.dumps({"text": "no messages"}),
        json.dumps({"messages": [{"role": "user", "content": "x"}, {"role": "robot", "content": "y"}]}),
        json.dumps({"messages": [{"role": "user", "content": "x"}]}),
        json.dumps({"messages": [{"role": "user", "content": "x"}, {"role": "assistant", "content": "out cubez()\n"}]}),
    )
    path = write_records(tmp_path / "train.jsonl", {"a cube": "out cube()\n"}, bad)
    records = data.read(str(path))
    assert len(records.rows) == 1
    assert [d.code for d in records.skipped] == ["PCG612"] * 5
    assert [d.span.line for d in records.skipped if d.span] == [2, 3, 4, 5, 6]
    text = PCGError(records.skipped, records.source).render()
    assert f"{path}:2:1" in text and "not JSON" in text
    assert "PCG012 unknown node 'cubez'" in text  # the program's own diagnostic, named
    assert "2 | not json" in text  # the line itself, with its caret


def test_cli_counts_skipped_lines_and_refuses_empty_data(tmp_path: pathlib.Path) -> None:
    empty = write_records(tmp_path / "bad.jsonl", {}, ("[1, 2]", "{"))
    run = pcgc("finetune", str(empty), "--out", str(tmp_path / "out"))
    assert run.returncode == 1, run.stderr
    assert "PCG612" in run.stderr and "error[PCG613]" in run.stderr and "2 lines skipped" in run.stderr
    assert f"--> {empty}" in run.stderr
    assert "Traceback" not in run.stderr
    assert not (tmp_path / "out").exists()  # nothing started, nothing written
    missing = pcgc("finetune", str(tmp_path / "nope.jsonl"), "--out", str(tmp_path / "out"))
    assert missing.returncode == 1 and "PCG613" in missing.stderr and "Traceback" not in missing.stderr


def test_cli_refuses_a_base_that_is_not_there_and_bad_flags(tmp_path: pathlib.Path) -> None:
    records = write_records(tmp_path / "train.jsonl", PROGRAMS)
    run = pcgc("finetune", str(records), "--out", str(tmp_path / "out"), "--base", str(tmp_path / "no-model"))
    assert run.returncode == 1 and "error[PCG614]" in run.stderr and "Traceback" not in run.stderr
    for flags in (["--rank", "0"], ["--lr", "-1"], ["--load-in-4bit"], ["--epochs", "x"]):
        bad = pcgc("finetune", str(records), "--out", str(tmp_path / "out"), *flags)
        assert bad.returncode == 2, (flags, bad.stderr)
        assert "Traceback" not in bad.stderr


def test_a_missing_or_foreign_adapter_is_refused_before_any_server_starts(tmp_path: pathlib.Path) -> None:
    fake = tmp_path / "adapter.gguf"
    fake.write_bytes(b"PK\x03\x04 not a gguf file")
    for path in (tmp_path / "missing.gguf", fake):
        run = pcgc("generate", "a chair", "-o", str(tmp_path / "x.pcg"), "--lora", str(path), timeout=60)
        assert run.returncode == 1, run.stderr
        assert "error[PCG618]" in run.stderr and "Traceback" not in run.stderr
    served = pcgc(
        "generate", "a chair", "-o", str(tmp_path / "x.pcg"), "--lora", str(fake), "--base-url", "http://127.0.0.1:9/v1"
    )
    assert served.returncode == 1 and "PCG618" in served.stderr and "embedded server" in served.stderr
    assert not (tmp_path / "x.pcg").exists()


def test_one_report_holds_the_base_and_the_tuned_model(tmp_path: pathlib.Path) -> None:
    from proc3d.llm.evaluate import plot, summarize, summary_markdown

    def row(model: str, split: str, ok: bool) -> dict[str, object]:
        return {
            "model": model, "split": split, "mode": "none", "examples": 0, "ok_first": ok, "ok": ok, "repairs": 0,
            "tokens_o200k": 10, "server_tokens": 20, "seconds": 1.0, "chamfer": None,
            "examples_retrieved": 0, "examples_fitted": 0,
        }  # fmt: skip

    rows = [row("base", "in_distribution", False), row("tuned", "in_distribution", True), row("tuned", "ood", False)]
    summary = summarize(rows)
    rates = {(t["model"], t["split"]): t["compiled"] for t in summary["table"]}
    assert rates == {
        ("base", "all"): 0.0,
        ("base", "in_distribution"): 0.0,
        ("tuned", "all"): 0.5,
        ("tuned", "in_distribution"): 1.0,
        ("tuned", "ood"): 0.0,
    }
    assert "| tuned | in_distribution | none | 0 | 1 | 100.0% |" in summary_markdown(summary)
    # The adapter's card (training.json beside it) joins the report: a section and the loss plot.
    card = {
        "command": "pcgc finetune ds/train.jsonl --out run", "steps": 3, "seconds": 61.5,
        "data": {"records": 40, "held_out_records": 4}, "settings": {"device": "cpu"},
        "loss": [[1, 2.5], [2, 1.9], [3, 1.2]], "held_out_loss": [[3, 1.4]],
    }  # fmt: skip
    summary["training"] = {"tuned": card}
    text = summary_markdown(summary)
    assert "## Training of `tuned`" in text
    assert "40 records, 3 steps in 61.5 s on cpu; loss 2.5 at step 1, 1.2 at step 3; held-out loss 1.4" in text
    plot(summary, rows, tmp_path)
    assert (tmp_path / "loss_tuned.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ── one real run ─────────────────────────────────────────────────────────────────────────────

STEPS = 12
TRAIN_FLAGS = ["--steps", str(STEPS), "--batch", "2", "--grad-accum", "1", "--lr", "3e-3", "--max-length", "384"]


def train_command(out: pathlib.Path) -> list[str]:
    train, held = out.parent / "train.jsonl", out.parent / "held_out.jsonl"
    return [
        *PCGC, "finetune", str(train), "--held-out", str(held), "--out", str(out), *TRAIN_FLAGS, "--save-steps", "2",
    ]  # fmt: skip


def train_env(llama_python: str, finetune_python: str) -> dict[str, str]:
    return {**os.environ, "PROC3D_LLAMA_PYTHON": llama_python, "PROC3D_FINETUNE_PYTHON": finetune_python}


@pytest.fixture(scope="module")
def tuned(tmp_path_factory: pytest.TempPathFactory, llama_python: str, finetune_python: str) -> pathlib.Path:
    """A run interrupted by Ctrl+C after its second checkpoint, then resumed to the end by the same
    command. Returns the output folder."""
    tmp = tmp_path_factory.mktemp("finetune")
    write_records(tmp / "train.jsonl", PROGRAMS)
    write_records(tmp / "held_out.jsonl", HELD_OUT)
    out = tmp / "run"
    command = train_command(out)
    env = train_env(llama_python, finetune_python)
    pipes = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE}
    first = subprocess.Popen(command, **pipes, text=True, cwd=ROOT, env=env, preexec_fn=default_signals)
    deadline = time.monotonic() + 900
    while not (out / "checkpoints" / "checkpoint-2" / "trainer_state.json").exists():
        assert first.poll() is None, first.communicate()[1][-3000:]
        assert time.monotonic() < deadline, "no checkpoint within 15 minutes"
        time.sleep(0.5)
    first.send_signal(signal.SIGINT)
    _, stopped = first.communicate(timeout=600)
    assert first.returncode == 130, stopped[-3000:]
    assert "error[PCG616]: training interrupted at step" in stopped and "Traceback" not in stopped
    assert not (out / "adapter.gguf").exists()  # nothing half: no adapter before the run ends
    resumed = subprocess.run(command, capture_output=True, text=True, cwd=ROOT, env=env, timeout=1200)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert "resuming from checkpoint-" in resumed.stderr
    return out


def test_training_lowers_the_loss_and_writes_a_card(tuned: pathlib.Path) -> None:
    card = json.loads((tuned / "training.json").read_text(encoding="utf-8"))
    steps = [s for s, _ in card["loss"]]
    assert steps == list(range(1, STEPS + 1)), "the curve spans the steps before the resume too"
    first, last = card["loss"][0][1], card["loss"][-1][1]
    # Six records seen five times over: the loss on their programs must at least halve.
    assert last < 0.5 * first, card["loss"]
    assert card["held_out_loss"], "the held-out records are evaluated"
    assert card["data"]["records"] == len(PROGRAMS) and card["data"]["held_out_records"] == len(HELD_OUT)
    assert card["data"]["fitted"] == len(PROGRAMS), "every tiny record is within --max-length"
    assert "within --max-length, trained on" in (tuned / "card.md").read_text(encoding="utf-8")
    assert card["command"].startswith("pcgc finetune ")
    assert (tuned / "loss.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tuned / "adapter.gguf").read_bytes()[:4] == b"GGUF"
    assert (tuned / "adapter" / "adapter_config.json").exists()
    held = [json.loads(line) for line in (tuned / "data" / "held_out.jsonl").read_text().splitlines()]
    trained = (tuned / "data" / "train.jsonl").read_text()
    assert held and all(h["prompt"][1]["content"] not in trained for h in held)


def answers(lora: pathlib.Path | None) -> list[str]:
    """The model's free answers (no grammar, greedy) to ASKED, with the system message trained on."""
    from proc3d.llm.client import Client
    from proc3d.llm.local import local_server

    with local_server(quiet=True, lora=str(lora) if lora else None) as endpoint:
        client = Client(endpoint)
        return [
            client.chat([{"role": "system", "content": prompt.INTRO}, {"role": "user", "content": q}], 96).text
            for q in ASKED
        ]


def parses(text: str) -> bool:
    from proc3d.llm.generate import extract_program

    try:
        parse_source(Source(extract_program(text), "answer.pcg"))
    except PCGError:
        return False
    return True


def test_the_served_adapter_writes_pcg_more_often_than_the_base(
    tuned: pathlib.Path, llama_python: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("PROC3D_LLAMA_PYTHON", llama_python)
    base = answers(None)
    tuned_answers = answers(tuned / "adapter.gguf")
    assert tuned_answers != base, "the adapter changes the model's output"
    base_rate, tuned_rate = sum(map(parses, base)), sum(map(parses, tuned_answers))
    assert tuned_rate > base_rate, (base, tuned_answers)


def test_generate_serves_the_adapter_under_free_decoding(tuned: pathlib.Path, llama_python: str) -> None:
    from proc3d.llm.local import gguf_path

    env = {**os.environ, "PROC3D_LLAMA_PYTHON": llama_python}
    out = tuned.parent / "ball.pcg"
    # --model-file: the base from a file of the user's (here a copy of the embedded one, under another name).
    model = tuned.parent / "my-base.gguf"
    shutil.copyfile(gguf_path(llama_python), model)
    run = pcgc(
        "generate", "a ball", "-o", str(out), "--model-file", str(model), "--lora", str(tuned / "adapter.gguf"),
        "--decoding", "none", "--repairs", "0", env=env,
    )  # fmt: skip
    assert "Traceback" not in run.stderr
    # The notice says which model answers.
    assert f"serving {model} with the adapter {tuned / 'adapter.gguf'}" in run.stderr
    # A trained prompt: the tuned model writes its program back, which compiles.
    assert run.returncode == 0, run.stderr[-2000:]
    from proc3d.driver import check_source

    check_source(Source(out.read_text(encoding="utf-8"), "ball.pcg"))


def test_a_run_at_its_last_step_is_finished_without_another(
    tuned: pathlib.Path, llama_python: str, finetune_python: str
) -> None:
    """The same command once more, its last checkpoint at the last step already (as after a Ctrl+C
    at step N and a rerun with --steps N): the adapter is written from that checkpoint, with no
    step more, and the card's training time still counts the runs before (last in this file: it
    writes the adapter again, with the same weights)."""
    before = json.loads((tuned / "training.json").read_text(encoding="utf-8"))
    env = train_env(llama_python, finetune_python)
    again = subprocess.run(train_command(tuned), capture_output=True, text=True, cwd=ROOT, env=env, timeout=1200)
    assert again.returncode == 0, again.stderr[-3000:]
    assert f"resuming from checkpoint-{STEPS}" in again.stderr
    card = json.loads((tuned / "training.json").read_text(encoding="utf-8"))
    assert card["steps"] == STEPS and card["loss"] == before["loss"], "no step after the last"
    recorded = json.loads((tuned / "checkpoints" / f"checkpoint-{STEPS}" / "proc3d_seconds.json").read_text())
    # This run trained nothing: a time of its own alone would be a few seconds of set-up.
    assert card["seconds"] >= recorded["seconds"] >= 0.8 * before["seconds"] > 0
    assert (tuned / "adapter.gguf").read_bytes()[:4] == b"GGUF"
