"""`pcgc dataset build SRC... --out DIR`: flags, the progress bars, the summary table."""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from typing import Any

from proc3d.dataset.pipeline import STAGES, Config, Run


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="pcgc dataset build",
        description="Build instruction-program pairs in stages (source, validate, render, caption, instruct, split, "
        "export), resumably: every stage's results are kept in DIR/cache by content hash. docs/dataset.md.",
    )
    p.add_argument("sources", nargs="+", metavar="SRC", help=".pcg programs, anything `pcgc extract` reads, folders")
    p.add_argument("--out", required=True, metavar="DIR", help="the dataset folder (made if missing)")
    p.add_argument("--dry-run", action="store_true", help="count items, calls, time and tokens per stage; run nothing")
    g = p.add_argument_group("engine")
    g.add_argument("--engine", choices=("local", "ray"), default="local", help="a process pool, or Ray (default local)")
    g.add_argument("-j", "--jobs", type=int, default=os.cpu_count() or 1, help="worker processes (local Ray: CPUs)")
    g.add_argument("--address", help="with --engine ray: 'auto' or ray://HOST:10001 to join a cluster")
    g = p.add_argument_group("items")
    g.add_argument(
        "--samples", type=int, help="parameter settings per source, the defaults first (4 for .pcg, 1 for extracted)"
    )
    g.add_argument("--seed", type=int, default=0, help="of the sampled settings and the split (default 0)")
    g.add_argument(
        "--near", type=float, default=None, help="near-duplicate threshold: Chamfer over the diagonal (default 0.005)"
    )
    g.add_argument("--test", type=float, default=0.1, help="the test share of each category's shapes (default 0.1)")
    g = p.add_argument_group("render")
    g.add_argument("--views", type=int, default=4, help="views per shape, tiled (default 4: a 2×2 tile)")
    g.add_argument("--size", type=int, default=256, help="pixels of each view, square (default 256)")
    g.add_argument("--no-render", action="store_true", help="skip rendering (then captions come from the describer)")
    g.add_argument("--render-batch", type=int, default=8, help="programs per Blender process (default 8)")
    g = p.add_argument_group("caption (an OpenAI-compatible vision endpoint; default: the part-label describer)")
    g.add_argument("--caption-model", help="the vision model, e.g. llava-v1.6-mistral-7b; turns captioning on")
    g.add_argument(
        "--caption-base-url",
        action="append",
        default=[],
        metavar="URL",
        help="its endpoint; repeat for a server per GPU node (default: --base-url, PCGC_LLM_BASE_URL)",
    )
    g.add_argument("--caption-api-key", help="its key (default: --api-key, PCGC_LLM_API_KEY or OPENAI_API_KEY)")
    g.add_argument("--caption-concurrency", type=int, default=4, help="requests in flight per endpoint (default 4)")
    g = p.add_argument_group("instruct (an OpenAI-compatible text endpoint; default: templates)")
    g.add_argument(
        "--base-url",
        action="append",
        default=[],
        metavar="URL",
        help="the endpoint, as for pcgc generate (PCGC_LLM_BASE_URL); repeat for a server per GPU node",
    )
    g.add_argument("--model", help="the model (PCGC_LLM_MODEL)")
    g.add_argument("--api-key", help="its key (PCGC_LLM_API_KEY, or OPENAI_API_KEY)")
    g.add_argument("--timeout", type=float, help="seconds per request (PCGC_LLM_TIMEOUT; default 120)")
    g.add_argument("--instruct-concurrency", type=int, default=4, help="requests in flight per endpoint (default 4)")
    g.add_argument(
        "--local-instruct", action="store_true", help="the embedded tiny model writes the instructions (slow, weak)"
    )
    return p


def main(argv: Sequence[str]) -> int:
    p = parser()
    args = p.parse_args(argv)
    for src in args.sources:
        if not os.path.exists(src):
            p.error(f"no such file or folder: {src}")
        if not (os.path.isfile(src) or os.path.isdir(src)):  # a FIFO or a device would block the read
            p.error(f"not a regular file or folder: {src}")
    checks = [
        (args.jobs >= 1, "-j must be at least 1"),
        (1 <= args.views <= 16, "--views must be 1 to 16"),
        (16 <= args.size <= 2048, "--size must be 16 to 2048 pixels"),
        (0 <= args.test <= 0.5, "--test must be between 0 and 0.5"),
        (args.samples is None or 1 <= args.samples <= 1000, "--samples must be 1 to 1000"),
        (args.near is None or args.near >= 0, "--near must be 0 or more"),
        (args.render_batch >= 1, "--render-batch must be at least 1"),
        (args.caption_concurrency >= 1 and args.instruct_concurrency >= 1, "a concurrency must be at least 1"),
        (not (args.caption_model and args.no_render), "--caption-model needs the renders: drop --no-render"),
        (args.address is None or args.engine == "ray", "--address is for --engine ray"),
        (not (args.local_instruct and args.base_url), "--local-instruct or --base-url, not both"),
        # The embedded model listens on this machine's loopback, where a cluster's workers cannot reach it.
        (not (args.local_instruct and args.address), "--local-instruct runs here: not with --address"),
    ]
    for ok, why in checks:
        if not ok:
            p.error(why)
    from proc3d.llm.client import Endpoint

    def endpoints(urls: list[str], model: str | None, key: str | None) -> list[Endpoint]:
        given: list[str | None] = list(urls) or [None]  # None: the environment's, if it names one
        found = [Endpoint.from_env(u, model, key, args.timeout) for u in given]
        return [e for e in found if e is not None]

    text = [] if args.local_instruct else endpoints(args.base_url, args.model, args.api_key)
    if args.model and not text and not args.local_instruct:
        p.error("--model names the instruction model: give its endpoint with --base-url (or PCGC_LLM_BASE_URL)")
    from proc3d.dataset.sources import SUFFIXES, find

    if not find(list(args.sources), args.out):
        p.error(f"no sources in {', '.join(args.sources)}: {', '.join(SUFFIXES)} files or PartNet shape folders")
    vision = []
    if args.caption_model:
        vision = endpoints(
            args.caption_base_url or args.base_url, args.caption_model, args.caption_api_key or args.api_key
        )
        if not vision:
            p.error("--caption-model needs an endpoint: --caption-base-url or --base-url")
    cfg = Config(
        sources=list(args.sources),
        out=args.out,
        samples=args.samples,
        seed=args.seed,
        views=args.views,
        size=args.size,
        render=not args.no_render,
        render_batch=args.render_batch,
        test=args.test,
        caption=vision,
        instruct=text,
        caption_limit=args.caption_concurrency,
        instruct_limit=args.instruct_concurrency,
        local_instruct=args.local_instruct,
    )
    if args.near is not None:
        cfg.near = args.near
    if args.dry_run:
        return dry_run(cfg, args)
    return build(cfg, args)


def dry_run(cfg: Config, args: argparse.Namespace) -> int:
    from proc3d.dataset.pipeline import estimate

    workers = args.jobs
    rows = estimate(cfg, workers)
    print(f"dry run: nothing is computed or sent; {args.engine} engine, {workers} workers", file=sys.stderr)
    lines = [("stage", "items", "cached", "endpoint calls", "about", "endpoint tokens")]
    for r in rows:
        lines.append(
            (
                r["stage"],
                f"{r['items']:,}",
                f"{r.get('cached', 0):,}" if "cached" in r else "-",
                f"{r['calls']:,}",
                _duration(r["seconds"]),
                f"{r['tokens']:,}",
            )
        )
    total = sum(r["seconds"] for r in rows)
    lines.append(
        ("all", "", "", f"{sum(r['calls'] for r in rows):,}", _duration(total), f"{sum(r['tokens'] for r in rows):,}")
    )
    print(_table(lines))
    print(
        "items after validation may be fewer (failures, duplicates); seconds assume this machine's per-item costs "
        "(docs/benchmarks.md) and 3 s a caption and 1 s an instruction per request in flight",
        file=sys.stderr,
    )
    return 0


def build(cfg: Config, args: argparse.Namespace) -> int:
    from proc3d.dataset.pipeline import build_dataset

    start = time.perf_counter()
    try:
        run = build_dataset(cfg, args.engine, args.jobs, args.address, progress_bar)
    except KeyboardInterrupt:
        print(
            f"\ninterrupted: what finished is kept in {os.path.join(cfg.out, 'cache')}; "
            "run the same command again to resume",
            file=sys.stderr,
        )
        return 130
    print(summary(run), file=sys.stderr)
    counts = run.card["counts"]["pairs"]
    print(
        f"wrote {cfg.out}: {counts['train'] + counts['test']} pairs ({counts['train']} train, {counts['test']} test) "
        f"from {run.card['kept']} items in {time.perf_counter() - start:.1f} s; "
        f"the card is {os.path.join(cfg.out, 'card.md')}",
        file=sys.stderr,
    )
    return 1 if run.failures else 0


def progress_bar(stage: str, total: int, cached: int) -> Any:
    from tqdm import tqdm

    return tqdm(
        total=total + cached,
        initial=cached,
        desc=f"{stage:<8}",
        unit="item",
        file=sys.stderr,
        mininterval=0.5 if sys.stderr.isatty() else 10.0,
        dynamic_ncols=True,
        leave=True,
    )


def summary(run: Run) -> str:
    lines = [("stage", "done", "cached", "dropped", "failed", "seconds")]
    for s in STAGES:
        st = run.stats[s]
        lines.append((s, str(st.done), str(st.cached), str(st.dropped), str(st.failed), f"{st.seconds:.1f}"))
    out = _table(lines)
    if run.failures:
        shown = run.failures[:10]
        out += "\nfailed (all of them in failures.jsonl):\n" + "\n".join(
            f"  {f['item']} [{f['stage']}]: {f['reason']}" for f in shown
        )
        if len(run.failures) > len(shown):
            out += f"\n  … and {len(run.failures) - len(shown)} more"
    return out


def _table(rows: Sequence[tuple[str, ...]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join(
        "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths, strict=True)))
        for r in rows
    )


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"
