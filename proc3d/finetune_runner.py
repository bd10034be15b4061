"""Runs inside the fine-tuning environment (tools/finetune_env.sh): trains a LoRA adapter, converts it.

    python finetune_runner.py SPEC.json

`pcgc finetune` has already read and checked the data; this script only trains. It imports torch,
transformers, peft and trl, never proc3d: the package is not installed in that environment (as
blender_runner.py is not in Blender's). It reports on stdout, one JSON object a line:
    {"event": "phase", "name": "load" | "train" | "save" | "convert"}
    {"event": "log", "step": 10, "of": 200, "loss": 1.23, "epoch": 0.4, "seconds": 12.5}
    {"event": "eval", "step": 200, "loss": 1.10}
    {"event": "history", "loss": [[1, 2.3], ...], "eval": [[25, 1.9], ...]}  (the curve, resumes included)
    {"event": "error", "kind": "base" | "memory" | "convert", "message": "..."}
    {"event": "interrupted", "step": 40}
    {"event": "done", "steps": 200, "seconds": 300.1}
and exits 0, 1 (an error it reported), 130 (interrupted: the last checkpoint is saved).

The SPEC's fields are written by proc3d/finetune/train.py (`runner_spec`).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from typing import Any

EVENTS = sys.stdout


def emit(**event: Any) -> None:
    EVENTS.write(json.dumps(event) + "\n")
    EVENTS.flush()


def events_apart() -> None:
    """The events keep the real stdout; whatever the libraries print goes to stderr (the log)."""
    global EVENTS
    EVENTS = os.fdopen(os.dup(1), "w", encoding="utf-8")
    os.dup2(2, 1)


class Stop:
    """The first SIGINT/SIGTERM asks the trainer to save a checkpoint and stop after this step;
    a second one stops at once (the checkpoint before it stays)."""

    requested = False

    @classmethod
    def install(cls) -> None:
        def handler(signum: int, frame: Any) -> None:
            if cls.requested:
                raise KeyboardInterrupt
            cls.requested = True

        signal.signal(signal.SIGINT, handler)
        signal.signal(signal.SIGTERM, handler)


def base_folder(spec: dict[str, Any]) -> str:
    """A Hugging Face folder for the base: the base itself, or saved once from the GGUF file's
    dequantized weights (the converter reads its config.json and tokenizer)."""
    from transformers import AutoModelForCausalLM, AutoTokenizer

    base = spec["base"]
    if os.path.isdir(base):
        return str(base)
    folder = spec["base_folder"]
    if os.path.isfile(os.path.join(folder, ".ready")):
        return str(folder)
    where, name = os.path.split(os.path.abspath(base))
    tokenizer = AutoTokenizer.from_pretrained(where, gguf_file=name)
    model = AutoModelForCausalLM.from_pretrained(where, gguf_file=name)
    config = model.config
    # transformers marks a model loaded from GGUF as quantized and will not save it; the weights
    # are already plain float tensors, so a fresh model of the same config takes them as they are.
    if hasattr(config, "quantization_config"):
        del config.quantization_config
    plain = AutoModelForCausalLM.from_config(config)
    plain.load_state_dict(model.state_dict())
    part = folder + ".part"
    shutil.rmtree(part, ignore_errors=True)
    plain.save_pretrained(part)
    tokenizer.save_pretrained(part)
    open(os.path.join(part, ".ready"), "w").close()
    shutil.rmtree(folder, ignore_errors=True)
    os.replace(part, folder)
    return str(folder)


def load(spec: dict[str, Any], folder: str) -> tuple[Any, Any]:
    import torch
    from transformers import AutoModelForCausalLM, AutoTokenizer

    torch.manual_seed(spec["seed"])
    tokenizer = AutoTokenizer.from_pretrained(folder)
    kwargs: dict[str, Any] = {"dtype": torch.float32}
    if spec["load_in_4bit"]:  # QLoRA: the base in 4 bits (bitsandbytes, on a GPU), the adapter in 16
        from transformers import BitsAndBytesConfig

        kwargs["quantization_config"] = BitsAndBytesConfig(
            load_in_4bit=True, bnb_4bit_quant_type="nf4", bnb_4bit_compute_dtype=torch.bfloat16
        )
        kwargs["dtype"] = torch.bfloat16
    model = AutoModelForCausalLM.from_pretrained(folder, **kwargs)
    if spec["device"] != "cpu" and not spec["load_in_4bit"]:
        model = model.to(spec["device"])
    if tokenizer.pad_token is None:
        tokenizer.pad_token = tokenizer.eos_token
    return model, tokenizer


def records(path: str) -> list[dict[str, Any]]:
    with open(path, encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]


def train(spec: dict[str, Any], model: Any, tokenizer: Any) -> tuple[int, bool]:
    """(the last step, whether it was interrupted)."""
    from datasets import Dataset
    from peft import LoraConfig
    from transformers import TrainerCallback
    from trl import SFTConfig, SFTTrainer

    started = time.monotonic()

    class Report(TrainerCallback):  # type: ignore[misc]
        def on_log(self, args: Any, state: Any, control: Any, logs: Any = None, **kw: Any) -> None:
            logs = logs or {}
            if "loss" in logs:
                emit(
                    event="log",
                    step=state.global_step,
                    of=state.max_steps,
                    loss=round(float(logs["loss"]), 5),
                    epoch=round(float(logs.get("epoch", 0.0)), 4),
                    seconds=round(time.monotonic() - started, 2),
                )
            if "eval_loss" in logs:
                emit(event="eval", step=state.global_step, loss=round(float(logs["eval_loss"]), 5))

        def on_step_end(self, args: Any, state: Any, control: Any, **kw: Any) -> None:
            if Stop.requested:
                control.should_save = True
                control.should_training_stop = True

        def on_save(self, args: Any, state: Any, control: Any, **kw: Any) -> None:
            # The training time so far, runs before a resume included, goes with the checkpoint.
            folder = os.path.join(args.output_dir, f"checkpoint-{state.global_step}")
            if os.path.isdir(folder):
                with open(os.path.join(folder, SECONDS), "w", encoding="utf-8") as f:
                    json.dump({"seconds": round(before + time.monotonic() - started, 2)}, f)

    train_set = Dataset.from_list(fitting(records(spec["train"]), tokenizer, spec["max_length"], "train"))
    eval_set = None
    if spec.get("eval"):
        held_out = fitting(records(spec["eval"]), tokenizer, spec["max_length"], "held_out")
        eval_set = Dataset.from_list(held_out) if held_out else None
    if len(train_set) == 0:
        emit(event="error", kind="long", message=f"every record is longer than {spec['max_length']} tokens")
        sys.exit(1)
    config = SFTConfig(
        output_dir=spec["checkpoints"],
        num_train_epochs=spec["epochs"],
        max_steps=spec["max_steps"] if spec["max_steps"] else -1,
        learning_rate=spec["learning_rate"],
        lr_scheduler_type="cosine",
        warmup_steps=spec["warmup_steps"],
        per_device_train_batch_size=spec["batch"],
        per_device_eval_batch_size=spec["batch"],
        gradient_accumulation_steps=spec["grad_accum"],
        max_length=spec["max_length"],
        logging_steps=1,
        save_steps=spec["save_steps"],
        save_total_limit=2,
        gradient_checkpointing=False,  # trl's default trades a second forward pass for memory: not needed here
        eval_strategy="no" if eval_set is None else "steps",
        eval_steps=spec["eval_steps"],
        seed=spec["seed"],
        data_seed=spec["seed"],
        report_to="none",
        use_cpu=spec["device"] == "cpu",
        bf16=spec["load_in_4bit"],
        disable_tqdm=True,
        dataloader_num_workers=0,
    )
    lora = LoraConfig(
        r=spec["rank"],
        lora_alpha=spec["alpha"],
        lora_dropout=spec["dropout"],
        target_modules=["q_proj", "k_proj", "v_proj", "o_proj", "gate_proj", "up_proj", "down_proj"],
        task_type="CAUSAL_LM",
    )
    trainer = SFTTrainer(
        model=model,
        args=config,
        train_dataset=train_set,
        eval_dataset=eval_set,
        processing_class=tokenizer,
        peft_config=lora,
        callbacks=[Report()],
    )
    resume = _last_checkpoint(spec["checkpoints"])
    before = _seconds_of(resume)
    if resume:
        emit(event="resume", checkpoint=os.path.basename(resume))
    if resume and 0 < spec["max_steps"] <= _step_of(resume):
        # The checkpoint is at the last step already (a run stopped there and finished with
        # --steps N): its weights are the result. trainer.train() would always take one more step.
        from peft import set_peft_model_state_dict
        from safetensors.torch import load_file
        from transformers import TrainerState

        set_peft_model_state_dict(trainer.model, load_file(os.path.join(resume, "adapter_model.safetensors")))
        trainer.state = TrainerState.load_from_json(os.path.join(resume, "trainer_state.json"))
    else:
        trainer.train(resume_from_checkpoint=resume)
    step = int(trainer.state.global_step)
    emit(event="seconds", seconds=round(before + time.monotonic() - started, 2))
    # The whole curve, the steps before a resume included (the checkpoint's state holds them).
    history = trainer.state.log_history
    emit(
        event="history",
        loss=[[int(h["step"]), round(float(h["loss"]), 5)] for h in history if "loss" in h],
        eval=[[int(h["step"]), round(float(h["eval_loss"]), 5)] for h in history if "eval_loss" in h],
    )
    if Stop.requested:
        return step, True
    if eval_set is not None and not any(h.get("step") == step and "eval_loss" in h for h in history):
        metrics = trainer.evaluate()
        emit(event="eval", step=step, loss=round(float(metrics["eval_loss"]), 5))
    emit(event="phase", name="save")
    part = spec["adapter"] + ".part"
    shutil.rmtree(part, ignore_errors=True)
    trainer.model.save_pretrained(part)
    shutil.rmtree(spec["adapter"], ignore_errors=True)
    os.replace(part, spec["adapter"])
    return step, False


def fitting(rows: list[dict[str, Any]], tokenizer: Any, max_length: int, which: str) -> list[dict[str, Any]]:
    """The records whose prompt and program fit in max_length tokens. A longer one is left out, not
    cut: a program cut short teaches a program without its output line."""

    def tokens(r: dict[str, Any]) -> int:
        ids = tokenizer.apply_chat_template(r["prompt"] + r["completion"], tokenize=True, return_dict=True)
        return len(ids["input_ids"])

    kept = [r for r in rows if tokens(r) <= max_length]
    emit(event="fit", which=which, kept=len(kept), dropped=len(rows) - len(kept), max_length=max_length)
    return kept


SECONDS = "proc3d_seconds.json"


def _step_of(checkpoint: str) -> int:
    with open(os.path.join(checkpoint, "trainer_state.json"), encoding="utf-8") as f:
        return int(json.load(f)["global_step"])


def _seconds_of(checkpoint: str | None) -> float:
    """The training time a checkpoint holds (0 for none, or one saved before it was recorded)."""
    try:
        with open(os.path.join(checkpoint or "", SECONDS), encoding="utf-8") as f:
            return float(json.load(f)["seconds"])
    except (OSError, ValueError, KeyError, TypeError):
        return 0.0


def _last_checkpoint(folder: str) -> str | None:
    if not os.path.isdir(folder):
        return None
    steps = [
        (int(name.split("-")[1]), name)
        for name in os.listdir(folder)
        if name.startswith("checkpoint-")
        and name.split("-")[1].isdigit()
        and os.path.isfile(os.path.join(folder, name, "trainer_state.json"))
    ]
    return os.path.join(folder, max(steps)[1]) if steps else None


def convert(spec: dict[str, Any], folder: str) -> None:
    """llama.cpp's own converter (from the llama-cpp-python sdist) writes the adapter as GGUF."""
    part = spec["gguf"] + ".part"
    run = subprocess.run(
        [sys.executable, spec["converter"], "--base", folder, "--outtype", "f16", "--outfile", part, spec["adapter"]],
        capture_output=True,
        text=True,
    )
    if run.returncode != 0 or not os.path.isfile(part):
        if os.path.isfile(spec["gguf"]):  # an earlier run's: it does not match the adapter just saved
            os.unlink(spec["gguf"])
        tail = (run.stderr or run.stdout).strip().splitlines()[-6:]
        emit(event="error", kind="convert", message=" | ".join(tail) or f"exit status {run.returncode}")
        sys.exit(1)
    os.replace(part, spec["gguf"])


def main() -> int:
    with open(sys.argv[1], encoding="utf-8") as f:
        spec = json.load(f)
    events_apart()
    Stop.install()
    started = time.monotonic()
    emit(event="phase", name="load")
    try:
        folder = base_folder(spec)
        model, tokenizer = load(spec, folder)
    except MemoryError as err:
        emit(event="error", kind="memory", message=str(err) or "MemoryError")
        return 1
    except Exception as err:  # whatever the loaders raise for a file they cannot read
        emit(event="error", kind="base", message=f"{type(err).__name__}: {err}"[:600])
        return 1
    emit(event="phase", name="train", parameters=sum(p.numel() for p in model.parameters()))
    try:
        step, interrupted = train(spec, model, tokenizer)
    except (MemoryError, RuntimeError) as err:
        if isinstance(err, RuntimeError) and "memory" not in str(err).lower():
            raise
        emit(event="error", kind="memory", message=str(err)[:600] or "MemoryError")
        return 1
    if interrupted:
        emit(event="interrupted", step=step)
        return 130
    emit(event="phase", name="convert")
    convert(spec, folder)
    emit(event="done", steps=step, seconds=round(time.monotonic() - started, 2))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:  # a second Ctrl+C: the checkpoint before this step is what resumes
        emit(event="interrupted", step=None)
        sys.exit(130)
