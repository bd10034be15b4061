"""The driver of `pcgc dataset build`: runs each stage's missing work on the engine, keeps every
result in the store, and writes the outputs whole, in id order.

Items are source shapes × parameter settings ("golden/chair@2"); pairs are items × instruction
levels ("golden/chair@2/long"). An item that fails at a stage is recorded with its reason and
takes no further part; the batch goes on. Ctrl+C stops the engine; what finished is in the store,
so the same command resumes.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, overload

from proc3d.dataset import describe as words
from proc3d.dataset import stages
from proc3d.dataset.dedupe import NEAR, duplicates
from proc3d.dataset.engines import Engine, Failed, Unit
from proc3d.dataset.sources import Source, content_hash, find
from proc3d.dataset.split import split
from proc3d.dataset.store import Store, dumps, key, sha256
from proc3d.llm.client import Endpoint

STAGES = ("source", "validate", "render", "caption", "instruct", "export")

# Seconds per item on one core of this machine (docs/benchmarks.md, tools/bench_dataset.py), and
# endpoint costs assumed for a 7B model served on one GPU: the basis of --dry-run's estimate.
COST = {"source": 0.09, "validate": 0.08, "render_view": 0.65, "render_start": 3.0, "caption": 3.0, "instruct": 1.0}
IMAGE_TOKENS = 576  # an image as LLaVA-1.5 sees it (24 × 24 patches); other models differ


@dataclass
class Config:
    sources: list[str]
    out: str
    samples: int | None = None  # None: 4 for .pcg programs, 1 for extracted shapes
    seed: int = 0
    views: int = 4
    size: int = 256
    render: bool = True
    render_batch: int = 8
    render_timeout: float = 120.0  # per program
    near: float = NEAR
    test: float = 0.1
    # Endpoints (a server per GPU node, say): item n goes to endpoint n mod their number; none
    # means the describer (captions) or the templates (instructions).
    caption: list[Endpoint] = field(default_factory=list)
    instruct: list[Endpoint] = field(default_factory=list)
    caption_limit: int = 4  # requests in flight, per endpoint
    instruct_limit: int = 4
    caption_tokens: int = 160
    instruct_tokens: int = 160
    local_instruct: bool = False  # the embedded tiny model writes the instructions

    def samples_of(self, s: Source) -> int:
        return self.samples if self.samples is not None else (4 if s.program else 1)


@dataclass
class Stat:
    done: int = 0
    cached: int = 0
    dropped: int = 0
    failed: int = 0
    seconds: float = 0.0


@dataclass
class Item:
    id: str
    shape: str
    source: str
    text: str
    check: dict[str, Any] = field(default_factory=dict)  # the validate stage's result
    image: str = ""  # path of the render below OUT
    png_key: str = ""
    caption: str = ""


class _Lazy(Sequence[Unit]):
    """A sequence of units, each made when it is asked for."""

    def __init__(self, make: Callable[[int], Unit], count: int) -> None:
        self._make, self._count = make, count

    def __len__(self) -> int:
        return self._count

    @overload
    def __getitem__(self, n: int) -> Unit: ...
    @overload
    def __getitem__(self, n: slice) -> Sequence[Unit]: ...
    def __getitem__(self, n: int | slice) -> Unit | Sequence[Unit]:
        if isinstance(n, slice):
            return [self._make(i) for i in range(self._count)[n]]
        if not -self._count <= n < self._count:
            raise IndexError(n)
        return self._make(n % self._count)


@dataclass(frozen=True)
class _Request:
    id: str  # an item (a caption) or an item/level (an instruction)


class Run:
    def __init__(self, cfg: Config, engine: Engine, progress: Callable[..., Any] | None = None) -> None:
        self.cfg = cfg
        self.engine = engine
        self.store = Store(cfg.out)
        self.stats = {s: Stat() for s in STAGES}
        self.failures: list[dict[str, str]] = []
        self.failed_ids: set[str] = set()
        self.items_seen = 0  # items the sources gave, before validation
        self.dropped: list[dict[str, str]] = []
        self._progress = progress

    # -- the stages -------------------------------------------------------------------------

    def build(self) -> list[dict[str, Any]]:
        """Every stage; the pairs, as written to OUT/pairs.jsonl."""
        sources = find(self.cfg.sources, self.cfg.out)
        self.sources_seen = len(sources)
        items = self.source(sources)
        items = self.validate(items)
        # The split is of every shape that passed validation, not of those that got through the
        # endpoints too: one shape's failed request must not move other shapes between sides.
        self.shapes = {it.shape: it.check["facts"]["category"] for it in reversed(items)}
        items = self.render(items)
        items = self.captions(items)
        pairs = self.instruct(items)
        return self.export(items, pairs)

    def source(self, sources: list[Source]) -> list[Item]:
        keyed: dict[str, str] = {}
        readable: list[Source] = []
        for s in sources:
            try:
                keyed[s.id] = source_key(self.cfg, s)
                readable.append(s)
            except OSError as err:
                self.fail(s.id, "source", f"cannot read it: {stages.reason_of(err)}")
        programs: dict[str, list[str]] = {}

        def done(s: Source, r: dict[str, Any]) -> Source:
            programs[s.id] = r["programs"]
            return s

        # Absolute paths: a cluster's workers do not start in the driver's folder.
        self._cached_or_run(
            "source",
            readable,
            keyed,
            lambda chunk: (
                stages.source_unit,
                ([(os.path.abspath(s.path), s.shown, self.cfg.samples_of(s)) for s in chunk], self.cfg.seed),
            ),
            8,
            done,
        )
        items = [
            Item(f"{s.id}@{n}", s.id, s.path, text) for s in sources if s.id in programs
            for n, text in enumerate(programs[s.id])
        ]  # fmt: skip
        self.items_seen = len(items)
        return sorted(items, key=lambda it: it.id)

    def validate(self, items: list[Item]) -> list[Item]:
        names = {it.id: _file_name(it.source) for it in items}
        keyed = {it.id: validate_key(names[it.id], it.text) for it in items}
        self._cached_or_run(
            "validate",
            items,
            keyed,
            lambda chunk: (stages.validate_unit, ([(names[it.id], it.text) for it in chunk],)),
            8,
            lambda it, r: dataclasses.replace(it, check=r),
        )
        ok = [it for it in items if it.check]
        dups = duplicates(((it.id, it.check) for it in ok), self.cfg.near)
        for item, (twin, how) in sorted(dups.items()):
            self.dropped.append({"item": item, "duplicate_of": twin, "measure": how})
        self.stats["validate"].dropped = len(dups)
        return [it for it in ok if it.id not in dups]

    def render(self, items: list[Item]) -> list[Item]:
        if not self.cfg.render:
            return items
        c = self.cfg
        blender = stages.blender_release() if items else ""
        keyed = {it.id: key("render", stages.VERSION, blender, it.text, c.views, c.size) for it in items}

        def done(it: Item, r: dict[str, Any]) -> Item:
            k = keyed[it.id]
            return dataclasses.replace(it, image=self.store.relpath("render", k, ".png"), png_key=k)

        self._cached_or_run(
            "render",
            items,
            keyed,
            lambda chunk: (
                stages.render_unit,
                ([(keyed[it.id], it.text) for it in chunk], c.views, c.size, c.render_timeout),
            ),
            c.render_batch,
            done,
            ext=".png",
        )
        return [it for it in items if it.image or not self._failed(it.id)]

    def captions(self, items: list[Item]) -> list[Item]:
        items = [it for it in items if not self._failed(it.id)]
        eps = self.cfg.caption
        if not eps:
            self.stats["caption"].done = len(items)
            return [
                dataclasses.replace(it, caption=words.describe(it.check["facts"], it.check["size"])) for it in items
            ]
        prompts = {it.id: words.caption_prompt(it.check["facts"], self.cfg.views) for it in items}
        png_key = {it.id: it.png_key for it in items}

        def png(i: str) -> bytes:  # read when its request is sent: 21K images do not fit in memory
            return self.store.get_bytes("render", png_key[i], ".png") or b""

        tokens = self.cfg.caption_tokens
        got = self._ask(
            "caption",
            eps,
            self.cfg.caption_limit,
            {i: key("caption", stages.VERSION, sha256(png(i)), eps[0].model, prompts[i], tokens) for i in prompts},
            lambda i, ep: (stages.caption_unit, (png(i), prompts[i], ep, tokens)),
        )
        return [dataclasses.replace(it, caption=got[it.id]) for it in items if it.id in got]

    def instruct(self, items: list[Item]) -> list[tuple[Item, str, str]]:
        eps = self.cfg.instruct
        want = [(it, lv) for it in items for lv in words.LEVELS]
        if not eps:
            self.stats["instruct"].done = len(want)
            return [(it, lv, words.template(lv, it.check["facts"], it.check["size"])) for it, lv in want]
        prompts = {
            f"{it.id}/{lv}": words.instruct_prompt(lv, it.check["facts"], it.check["size"], it.caption)
            for it, lv in want
        }
        tokens = self.cfg.instruct_tokens
        got = self._ask(
            "instruct",
            eps,
            self.cfg.instruct_limit,
            {p: key("instruct", stages.VERSION, eps[0].model, prompts[p], tokens) for p in prompts},
            lambda p, ep: (stages.instruct_unit, (prompts[p], ep, tokens)),
        )
        return [(it, lv, got[f"{it.id}/{lv}"]) for it, lv in want if f"{it.id}/{lv}" in got]

    def _ask(
        self,
        stage: str,
        eps: list[Endpoint],
        limit: int,
        keyed: dict[str, str],
        unit: Callable[[str, Endpoint], Unit],
    ) -> dict[str, str]:
        """One endpoint request per id (the n-th to endpoint n mod their number, at most `limit`
        in flight on each): id -> the reply's text, for those that gave one."""
        remote = [dataclasses.replace(ep, health=None, restart=None) for ep in eps]  # its health and restart stay here
        lane = {i: n % len(eps) for n, i in enumerate(keyed)}
        got: dict[str, str] = {}

        def keep(r: _Request, result: dict[str, Any]) -> _Request:
            got[r.id] = result["text"]
            return r

        self._cached_or_run(
            stage,
            [_Request(i) for i in keyed],
            keyed,
            lambda chunk: unit(chunk[0].id, remote[lane[chunk[0].id]]),
            1,
            keep,
            kind="io",
            limit=limit,
            lane=lambda chunk: lane[chunk[0].id],
        )
        return got

    def export(self, items: list[Item], pairs: list[tuple[Item, str, str]]) -> list[dict[str, Any]]:
        sides = split(self.shapes, self.cfg.test, self.cfg.seed)
        count = _token_counter()
        rows = []
        for it, level, text in pairs:
            rows.append(
                {
                    "id": f"{it.id}/{level}",
                    "item": it.id,
                    "shape": it.shape,
                    "split": sides[it.shape],
                    "category": it.check["facts"]["category"],
                    "level": level,
                    "instruction": text,
                    "program": it.text,
                    "caption": it.caption,
                    "caption_source": self.caption_source(),
                    "instruction_source": self.instruction_source(),
                    "image": it.image or None,
                    "parts": it.check["facts"]["parts"],
                    "params": len(it.check["facts"]["settings"]),
                    "tokens": count(it.text) if count else None,
                    "source": it.source,
                }
            )
        rows.sort(key=lambda r: r["id"])
        start = time.perf_counter()
        self.write(rows)
        self.stats["export"].done = len(rows)
        self.stats["export"].seconds = time.perf_counter() - start
        return rows

    def write(self, pairs: list[dict[str, Any]]) -> None:
        from proc3d.dataset import export

        kept = len({p["item"] for p in pairs})
        card_md, self.card = export.card(pairs, info(self, self.sources_seen, self.items_seen, kept))
        files = {
            "train.jsonl": export.jsonl([export.chat_row(p) for p in pairs if p["split"] == "train"]),
            "test.jsonl": export.jsonl([export.chat_row(p) for p in pairs if p["split"] == "test"]),
            "pairs.jsonl": export.jsonl(pairs),
            "failures.jsonl": export.jsonl(sorted(self.failures, key=lambda f: (f["item"], f["stage"]))),
            "duplicates.jsonl": export.jsonl(self.dropped),
            "card.json": dumps(self.card) + "\n",
            "card.md": card_md,
        }
        export.write_all(self.cfg.out, files)

    # -- the machinery ------------------------------------------------------------------------

    def _cached_or_run(
        self,
        stage: str,
        items: Sequence[Any],
        keyed: dict[str, str],
        unit: Callable[[list[Any]], Unit],
        batch: int,
        done: Callable[[Any, dict[str, Any]], Any],
        kind: str = "cpu",
        limit: int = 0,
        ext: str = ".json",
        lane: Callable[[list[Any]], int] | None = None,
    ) -> None:
        """Each item's result from the store, or computed (`batch` items a unit) and stored; `done`
        makes the item carry it. Items are updated in place in `items` (a list)."""
        st = self.stats[stage]
        assert isinstance(items, list)
        index = {it.id: n for n, it in enumerate(items)}
        todo = []
        for it in items:
            k = keyed[it.id]
            if ext == ".png":
                hit: dict[str, Any] | None = {} if self.store.has(stage, k, ext) else None
            else:
                hit = self.store.get(stage, k)
            if hit is None:
                todo.append(it)
            else:
                st.cached += 1
                items[index[it.id]] = done(it, hit)
        chunks = [todo[i : i + batch] for i in range(0, len(todo), batch)]
        serial = False
        while chunks:
            retry: list[list[Any]] = []
            for chunk, result in self._units(stage, chunks, unit, kind, limit, lane, serial):
                if isinstance(result, Failed) and len(chunk) > 1:
                    retry += [[it] for it in chunk]  # a unit that raised or lost its worker: one by one
                    continue
                results = [{"failed": result.reason}] * len(chunk) if isinstance(result, Failed) else result
                if isinstance(results, dict):
                    results = [results]
                for it, r in zip(chunk, results, strict=True):
                    if "failed" in r:
                        self.fail(it.id, stage, r["failed"])
                        continue
                    k = keyed[it.id]
                    if ext == ".png":
                        self.store.put_bytes(stage, k, r["png"], ext)
                        r = {}
                    else:
                        self.store.put(stage, k, r)
                    st.done += 1
                    items[index[it.id]] = done(it, r)
            # The retried one at a time: a worker that dies again then takes no other item with it.
            chunks, serial = retry, True

    def _units(
        self,
        stage: str,
        chunks: list[list[Any]],
        unit: Callable[[list[Any]], Unit],
        kind: str,
        limit: int,
        lane: Callable[[list[Any]], int] | None,
        serial: bool,
    ) -> Iterator[tuple[list[Any], Any]]:
        """(chunk, its result) as the engine finishes them. A unit is made only when the engine
        submits it: a caption unit holds its image, and 21K images do not fit in the driver."""
        units = _Lazy(lambda n: unit(chunks[n]), len(chunks))
        lanes = [lane(c) for c in chunks] if lane else []
        for n, result in self.run(stage, units, [len(c) for c in chunks], kind, limit, lanes, serial):
            yield chunks[n], result

    def run(
        self,
        stage: str,
        units: Sequence[Unit],
        sizes: list[int],
        kind: str,
        limit: int,
        lanes: Sequence[int] = (),
        serial: bool = False,
    ) -> Iterator[tuple[int, Any]]:
        st = self.stats[stage]
        start = time.perf_counter()
        bar = self._progress(stage, sum(sizes), st.cached) if self._progress and units else None
        try:
            for n, result in self.engine.run(units, kind, limit, lanes, serial):
                yield n, result
                if bar is not None:
                    bar.update(sizes[n])
        finally:
            if bar is not None:
                bar.close()
            st.seconds += time.perf_counter() - start

    def fail(self, item: str, stage: str, reason: str) -> None:
        self.failures.append({"item": item, "stage": stage, "reason": reason})
        self.failed_ids.add(item)
        self.stats[stage].failed += 1

    def _failed(self, item: str) -> bool:
        return item in self.failed_ids

    def caption_source(self) -> str:
        return f"model:{self.cfg.caption[0].model}" if self.cfg.caption else "describer"

    def instruction_source(self) -> str:
        return f"model:{self.cfg.instruct[0].model}" if self.cfg.instruct else "template"


def _file_name(source: str) -> str:
    """The name a program is compiled under: its file's, an extracted shape's with .pcg."""
    base = os.path.basename(source.rstrip("/\\")) or "shape"
    return base if base.endswith(".pcg") else os.path.splitext(base)[0] + ".pcg"


def _token_counter() -> Callable[[str], int] | None:
    from proc3d.extract.dataset import token_counter

    return token_counter()


def build_dataset(
    cfg: Config,
    engine: str = "local",
    jobs: int = 1,
    address: str | None = None,
    progress: Callable[[str, int, int], Any] | None = None,
) -> Run:
    """Build the dataset of `cfg` into cfg.out on the engine ("local" or "ray"); the Run holds the
    stats, failures and card. For build scripts: the command is this plus its flags and summary.
    Raises KeyboardInterrupt after stopping the engine; what finished stays in the store."""
    from proc3d.dataset.engines import make_engine

    with contextlib.ExitStack() as stack:
        if cfg.local_instruct:
            from proc3d.llm.local import local_server

            # One request at a time: llama-cpp-python's server cuts off an answer when another
            # request arrives (its interrupt_requests), which would leave the first one empty.
            local = stack.enter_context(local_server(quiet=True))
            cfg = dataclasses.replace(cfg, instruct=[local], instruct_limit=1)
        runner = make_engine(engine, jobs, address)
        stack.callback(runner.close)  # on Ctrl+C too: workers stopped, Ray shut down
        run = Run(cfg, runner, progress)
        try:
            run.build()
        except KeyboardInterrupt:
            runner.abort()  # the workers stopped now, not waited for
            raise
    return run


def info(run: Run, sources: int, items: int, kept: int) -> dict[str, Any]:
    c = run.cfg
    near = sum(d["measure"] == "near" for d in run.dropped)
    return {
        "sources": sources,
        "items": items,
        "kept": kept,
        "samples": "4 settings per .pcg program and 1 per extracted shape"
        if c.samples is None
        else f"{c.samples} settings per source",
        "duplicates": {"exact": len(run.dropped) - near, "near": near},
        "near_measure": f"same program up to its numbers and Chamfer under {c.near:g} of the diagonal",
        # Sources and items left out; a pair whose instruction failed leaves its item in.
        "failed_items": len({f["item"] for f in run.failures if f["stage"] != "instruct"}),
        "failed_pairs": sum(f["stage"] == "instruct" for f in run.failures),
        "render": f"Blender Workbench, {c.views} views of {c.size}×{c.size} px tiled" if c.render else "none",
        "captions": (
            f"by the vision model {c.caption[0].model}"
            if c.caption
            else "by the deterministic part-label describer (no vision model was used)"
        ),
        "instructions": (
            f"by the text model {c.instruct[0].model}, at three levels (short, medium, long)"
            if c.instruct
            else "templated from the part labels and parameter values (no text model was used), "
            "at three levels (short, medium, long)"
        ),
        "split": f"by shape, stratified by category, {round(100 * (1 - c.test))}/{round(100 * c.test)} (seed {c.seed})",
    }


def source_key(cfg: Config, s: Source) -> str:
    """What a source's programs depend on; OSError if it cannot be read."""
    return key("source", stages.VERSION, content_hash(s.path), s.shown, cfg.samples_of(s), cfg.seed)


def validate_key(name: str, text: str) -> str:
    return key("validate", stages.VERSION, stages.POINTS, name, text)


def estimate(cfg: Config, workers: int) -> list[dict[str, Any]]:
    """--dry-run: per stage, how many items and endpoint calls, and about how long and how many
    tokens. It computes nothing but the sources' hashes, and reads what the store has of the
    sources and their validation (the renders' keys need Blender's release, so they count as to do)."""
    store = Store(cfg.out)
    srcs = find(cfg.sources, cfg.out)
    items = cached_items = cached_sources = 0
    for s in srcs:
        try:
            got = store.get("source", source_key(cfg, s))
        except OSError:
            continue
        cached_sources += got is not None
        programs = got.get("programs", []) if got else []
        items += len(programs) if got else cfg.samples_of(s)
        cached_items += sum(store.has("validate", validate_key(_file_name(s.path), t)) for t in programs)
    pairs = items * len(words.LEVELS)
    renders = math.ceil(items / max(cfg.render_batch, 1))
    instruct_calls = pairs if cfg.instruct or cfg.local_instruct else 0
    if cfg.local_instruct:  # the embedded model: one request at a time, about 5 s each on 2 cores
        instruct_s, instruct_tokens = pairs * 5.0, 0
    else:
        instruct_s = pairs * COST["instruct"] / (cfg.instruct_limit * len(cfg.instruct)) if cfg.instruct else 0.0
        instruct_tokens = pairs * (220 + cfg.instruct_tokens) if cfg.instruct else 0
    todo = items - cached_items
    rows = [
        {"stage": "source", "items": len(srcs), "cached": cached_sources, "calls": 0,
         "seconds": (len(srcs) - cached_sources) * COST["source"] / workers, "tokens": 0},
        {"stage": "validate", "items": items, "cached": cached_items, "calls": 0,
         "seconds": todo * COST["validate"] / workers, "tokens": 0},
        {"stage": "render", "items": items if cfg.render else 0, "calls": 0,
         "seconds": (items * cfg.views * COST["render_view"] + renders * COST["render_start"]) / workers
         if cfg.render else 0.0, "tokens": 0},
        {"stage": "caption", "items": items, "calls": items if cfg.caption else 0,
         "seconds": items * COST["caption"] / (cfg.caption_limit * len(cfg.caption)) if cfg.caption else 0.0,
         "tokens": items * (IMAGE_TOKENS + 80 + cfg.caption_tokens) if cfg.caption else 0},
        {"stage": "instruct", "items": pairs, "calls": instruct_calls, "seconds": instruct_s,
         "tokens": instruct_tokens},
    ]  # fmt: skip
    return rows
