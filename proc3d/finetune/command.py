"""`pcgc finetune DATA.jsonl --out DIR`: a LoRA adapter for the embedded model (or another), served by
`pcgc generate --lora DIR/adapter.gguf`. docs/finetune.md is the guide."""

from __future__ import annotations

import argparse
import json
import pathlib
import shlex
import sys
from collections.abc import Sequence
from dataclasses import asdict
from typing import Any

from proc3d.diagnostics import Diagnostic, PCGError, Source
from proc3d.finetune import data, train

CARD = "training.json"


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="pcgc finetune",
        description="Train a LoRA adapter on instruction-program pairs (the chat JSONL of `pcgc dataset build`) "
        "and convert it to GGUF for the embedded server (docs/finetune.md).",
    )
    p.add_argument("data", help="train.jsonl: one chat record a line (system, user, assistant: the program)")
    p.add_argument("--out", required=True, help="the output folder (adapter/, adapter.gguf, training.json, loss.png)")
    p.add_argument("--held-out", metavar="JSONL", help="records never trained on, for the held-out loss (test.jsonl)")
    p.add_argument(
        "--base",
        help="the model to adapt: a GGUF file or a Hugging Face model folder (default: the embedded SmolLM2-135M)",
    )
    d = train.Settings("")
    p.add_argument("--epochs", type=float, default=d.epochs, help=f"passes over the data (default {d.epochs:g})")
    p.add_argument("--steps", type=int, default=0, help="stop after this many optimizer steps (default: the epochs)")
    p.add_argument("--lr", type=float, default=d.learning_rate, help=f"learning rate (default {d.learning_rate:g})")
    p.add_argument("--rank", type=int, default=d.rank, help=f"LoRA rank (default {d.rank})")
    p.add_argument("--alpha", type=int, default=d.alpha, help=f"LoRA alpha (default {d.alpha})")
    p.add_argument("--batch", type=int, default=d.batch, help=f"records per step and device (default {d.batch})")
    p.add_argument("--grad-accum", type=int, default=d.grad_accum, help=f"batches per step (default {d.grad_accum})")
    p.add_argument("--max-length", type=int, default=d.max_length, help=f"tokens per record (default {d.max_length})")
    p.add_argument("--save-steps", type=int, default=d.save_steps, help=f"checkpoint interval (default {d.save_steps})")
    p.add_argument("--seed", type=int, default=d.seed)
    p.add_argument("--device", default="cpu", help="cpu (default), cuda, cuda:1, mps")
    p.add_argument("--load-in-4bit", action="store_true", help="QLoRA: the base in 4 bits (bitsandbytes; CUDA only)")
    p.add_argument("--restart", action="store_true", help="discard the checkpoints of an earlier run in --out")
    return p


def main(argv: Sequence[str]) -> int:
    p = parser()
    args = p.parse_args(argv)
    for name in ("epochs", "rank", "alpha", "batch", "grad_accum", "max_length", "save_steps"):
        if getattr(args, name) <= 0:
            p.error(f"--{name.replace('_', '-')} must be more than 0")
    if args.steps < 0 or args.lr <= 0:
        p.error("--steps must be 0 or more and --lr more than 0")
    if args.load_in_4bit and not args.device.startswith("cuda"):
        p.error("--load-in-4bit needs --device cuda (bitsandbytes' 4-bit kernels run on NVIDIA GPUs)")
    out = pathlib.Path(args.out)
    records = _read(args.data)
    held_out = _read(args.held_out) if args.held_out else None
    for r in (records, held_out):
        if r is not None and r.skipped:
            print(PCGError(r.skipped, r.source).render(), file=sys.stderr)
    if not records.rows:
        raise _refused(
            "PCG613",
            f"{args.data} has no training record ({_lines(len(records.skipped))} skipped)",
            "build one with `pcgc dataset build PROGRAMS --out DS` and train on DS/train.jsonl",
            args.data,
        )
    base = args.base or _embedded_base()
    if not (pathlib.Path(base).is_file() or (pathlib.Path(base) / "config.json").is_file()):
        raise _refused(
            "PCG614",
            f"the base model {base} cannot be loaded: no such file or model folder",
            "--base takes a GGUF file or a Hugging Face model folder (with config.json)",
            "pcgc finetune",
        )
    settings = train.Settings(
        base=base,
        epochs=args.epochs,
        max_steps=args.steps,
        learning_rate=args.lr,
        rank=args.rank,
        alpha=args.alpha,
        batch=args.batch,
        grad_accum=args.grad_accum,
        max_length=args.max_length,
        device=args.device,
        load_in_4bit=args.load_in_4bit,
        seed=args.seed,
        save_steps=args.save_steps,
    )
    held = len(held_out.rows) if held_out else 0
    print(
        f"finetune: {len(records.rows)} records ({_lines(len(records.skipped))} skipped), {held} held out; base {base}",
        file=sys.stderr,
    )
    bar = _Bar()
    outcome = train.run(settings, out, records, held_out if held_out and held_out.rows else None, args.restart, bar)
    if outcome.interrupted:
        print("\n" + train.interrupted(outcome.steps, out).render(None), file=sys.stderr)
        return 130
    card = _card(args, argv, settings, records, held_out, outcome, bar.fitted.get("train"))
    _write_card(out, card)
    first, last = outcome.losses[0][1] if outcome.losses else None, outcome.losses[-1][1] if outcome.losses else None
    print(
        f"wrote {out}/adapter.gguf: {outcome.steps} steps in {card['seconds']:.0f} s of training, loss {first} → {last}"
        + (f", held-out loss {outcome.held_out[-1][1]}" if outcome.held_out else "")
        + f'\nserve it: pcgc generate "a chair" -o chair.pcg --lora {out}/adapter.gguf',
        file=sys.stderr,
    )
    return 0


def _lines(n: int) -> str:
    return f"{n} line{'s' if n != 1 else ''}"


def _read(path: str) -> data.Records:
    try:
        return data.read(path)
    except (OSError, UnicodeDecodeError) as err:
        why = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
        raise _refused(
            "PCG613", f"cannot read {path}: {why}", "give the train.jsonl of `pcgc dataset build`", path
        ) from None


def _refused(code: str, message: str, hint: str, where: str) -> PCGError:
    """An input pcgc finetune refuses before anything runs: nothing is written."""
    return PCGError([Diagnostic(code, message, None, hint)], Source("", where))


def _embedded_base() -> str:
    from proc3d.llm import local

    return local.gguf_path(local.llama_python())


class _Bar:
    """A progress line per step, on stderr: step, loss, time per step."""

    def __init__(self) -> None:
        self.bar: Any = None
        self.fitted: dict[str, int] = {}  # records within --max-length, by which set ("train", "held_out")

    def __call__(self, event: dict[str, Any]) -> None:
        kind = event.get("event")
        if kind == "phase":
            print(f"finetune: {event['name']}", file=sys.stderr)
        elif kind == "resume":
            print(f"finetune: resuming from {event['checkpoint']}", file=sys.stderr)
        elif kind == "log":
            if self.bar is None:
                from tqdm import tqdm

                # Opened at the first step reported (or the one resumed from): its rate counts from there.
                bar = {"desc": "train", "unit": "step", "file": sys.stderr, "dynamic_ncols": True}
                self.bar = tqdm(total=event["of"], initial=event["step"], **bar)
            self.bar.n = event["step"]
            self.bar.set_postfix(loss=event["loss"], refresh=False)
            self.bar.refresh()
            if event["step"] >= event["of"]:
                self.bar.close()
        elif kind == "fit":
            self.fitted[event["which"]] = event["kept"]
            if event["dropped"]:
                print(
                    f"finetune: {event['dropped']} {event['which'].replace('_', '-')} records are longer than "
                    f"--max-length {event['max_length']} tokens and are left out ({event['kept']} kept)",
                    file=sys.stderr,
                )
        elif kind == "eval":
            print(f"finetune: held-out loss {event['loss']} at step {event['step']}", file=sys.stderr)


def _card(
    args: argparse.Namespace,
    argv: Sequence[str],
    settings: train.Settings,
    records: data.Records,
    held_out: data.Records | None,
    outcome: train.Outcome,
    fitted: int | None,
) -> dict[str, Any]:
    from proc3d import __version__

    return {
        "pcgc": __version__,
        "command": "pcgc finetune " + " ".join(shlex.quote(a) for a in argv),
        "data": {
            "path": args.data,
            "records": len(records.rows),
            "fitted": fitted,  # of those, the ones within --max-length: what was trained on
            "skipped": len(records.skipped),
            "digest": records.digest,
            "held_out": args.held_out,
            "held_out_records": len(held_out.rows) if held_out else 0,
        },
        "settings": {**asdict(settings), "base": settings.base},
        "steps": outcome.steps,
        # The steps' time over every run that made the adapter (a stopped run and its resume), and
        # this last run's from start to end (loading, held-out loss, conversion included).
        "seconds": round(outcome.seconds if outcome.training_seconds is None else outcome.training_seconds, 1),
        "run_seconds": round(outcome.seconds, 1),
        "loss": [[s, x] for s, x in outcome.losses],
        "held_out_loss": [[s, x] for s, x in outcome.held_out],
        "system_prompt": "proc3d.llm.prompt.INTRO",
    }


def _write_card(out: pathlib.Path, card: dict[str, Any]) -> None:
    from proc3d.output import write_output

    write_output(str(out / CARD), json.dumps(card, indent=1) + "\n")
    loss = card["loss"]
    lines = [
        "# LoRA adapter (pcgc finetune)",
        "",
        f"- command: `{card['command']}`",
        f"- base: `{card['settings']['base']}`",
        f"- data: {card['data']['records']} records from `{card['data']['path']}` ({card['data']['skipped']} skipped), "
        f"{card['data']['held_out_records']} held out" + _fitted(card["data"]),
        f"- steps: {card['steps']} in {card['seconds']} s of training (the last run took {card['run_seconds']} s); "
        f"LoRA rank {card['settings']['rank']}, "
        f"alpha {card['settings']['alpha']}, learning rate {card['settings']['learning_rate']}",
        f"- loss: {loss[0][1] if loss else '–'} at step {loss[0][0] if loss else '–'}, "
        f"{loss[-1][1] if loss else '–'} at step {loss[-1][0] if loss else '–'}",
    ]
    if card["held_out_loss"]:
        lines.append(f"- held-out loss: {card['held_out_loss'][-1][1]}")
    lines += ["", "Serve it: `pcgc generate PROMPT -o OUT.pcg --lora adapter.gguf` (see docs/finetune.md).", ""]
    write_output(str(out / "card.md"), "\n".join(lines))
    plot_loss(card, out / "loss.png")


def _fitted(data_card: dict[str, Any]) -> str:
    fitted = data_card.get("fitted")
    return "" if fitted is None else f"; {fitted} within --max-length, trained on"


def plot_loss(card: dict[str, Any], path: pathlib.Path) -> bool:
    """The loss curve, training and held out, where matplotlib is installed (the llm extra)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    from proc3d.output import output_file

    fig, ax = plt.subplots(figsize=(6, 3.5))
    if card["loss"]:
        ax.plot([s for s, _ in card["loss"]], [x for _, x in card["loss"]], label="training")
    if card["held_out_loss"]:
        ax.plot([s for s, _ in card["held_out_loss"]], [x for _, x in card["held_out_loss"]], "o-", label="held out")
    ax.set_xlabel("step")
    ax.set_ylabel("loss (cross-entropy on the program)")
    records, fitted = card["data"]["records"], card["data"].get("fitted")
    within = f"{fitted} of {records} records within --max-length" if fitted is not None else f"{records} records"
    ax.set_title(f"{within}, {card['steps']} steps, {card['seconds']:.0f} s")
    ax.legend()
    fig.tight_layout()
    with output_file(str(path), ".png") as png:
        fig.savefig(png, dpi=100, metadata={"Software": None})
    plt.close(fig)
    return True
