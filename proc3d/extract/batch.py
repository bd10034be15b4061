"""`pcgc extract`: one input to one program, or a folder of thousands in parallel.

Batch mode finds every input under DIR (StructureNet `.json` files, PartNet shape folders holding
`result_after_merging.json`, and `.glb`/`.gltf`/`.obj` part-segmented meshes), writes
`OUT/<relative path>.pcg` for each, in `-j` worker processes, with a progress line on stderr.
One bad file never stops the batch: it is listed with its reason in the summary. An output that
exists and is newer than its input is skipped, so an interrupted batch resumes where it stopped.
Each program is written whole (a temporary file, then a rename) or not at all.
"""

from __future__ import annotations

import os
import pathlib
import sys
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

MESH_SUFFIXES = (".glb", ".gltf", ".obj")


@dataclass
class Outcome:
    source: str
    status: str  # "written", "skipped" or "failed"
    reason: str = ""
    notes: list[str] = field(default_factory=list)
    leaves: int = 0
    compacted: int = 0
    chars: int = 0
    plain_chars: int = 0


def program_name(path: pathlib.Path) -> str:
    from proc3d.extract.names import identifier

    stem = path.name if path.is_dir() else path.stem
    return identifier(stem) or "shape"


def extract_one(source: str, out: str, symmetry: bool = True, style: str = "compact", verify: bool = False) -> Outcome:
    """Extract one input to one .pcg file (whole or not at all). A bad input is an Outcome; what
    no input can fix (an output path that cannot be written, trimesh missing) raises PCGError."""
    from proc3d.diagnostics import PCGError
    from proc3d.extract.hierarchy import ExtractError, load
    from proc3d.extract.names import comment
    from proc3d.extract.program import build
    from proc3d.output import make_folders, write_output

    src = pathlib.Path(source)
    try:
        h = load(src)
        e = build(h, program_name(src), symmetry, style=style, verify=verify)
    except PCGError:
        raise
    except ExtractError as err:
        return Outcome(source, "failed", comment(str(err)))  # labels in reasons: no control characters
    except RecursionError:
        return Outcome(source, "failed", "the hierarchy is nested too deeply")
    except Exception as err:  # one odd input must not stop a batch of thousands: report it and go on
        return Outcome(source, "failed", comment(f"unexpected {type(err).__name__}: {err}"))
    make_folders(os.path.dirname(out) or ".")
    write_output(out, e.text)
    notes = [comment(n) for n in e.notes]
    return Outcome(source, "written", "", notes, e.leaves, e.compacted, len(e.text), e.plain_chars)


def extract_error(shown: str, reason: str) -> Exception:
    """The PCG500 diagnostic for one input that cannot be extracted, for the reason extract_one gave."""
    from proc3d.diagnostics import Diagnostic, PCGError, Source

    return PCGError([Diagnostic("PCG500", f"cannot extract {shown}: {reason}", None, _hint(reason))], Source("", shown))


def _hint(reason: str) -> str:
    if "bytes pcgc reads" in reason:
        return "extract a sub-tree of the shape, or keep symmetry on (the default) so copies are written once"
    if "JSON" in reason:
        return "StructureNet hierarchies are JSON: see ../shared/data/structurenet/README.md for the format"
    if "box" in reason:
        return "every leaf needs a box of 12 numbers (centre, edge lengths, dir1, dir2)"
    if "obj" in reason:
        return "a PartNet shape needs result_after_merging.json and objs/<name>.obj for every leaf"
    return "see docs/extract.md for the inputs pcgc extract reads"


KINDS = (
    ("degenerate box", "degenerate box"),
    ("malformed JSON", "malformed JSON"),
    ("cycle", "cycle in the hierarchy"),
    ("needs a 'box'", "leaf without a box"),
    ("needs a '", "node without a label"),
    ("must be an object", "malformed node"),
    ("must be a list", "malformed node"),
    ("cannot read", "unreadable file"),
    ("bytes pcgc reads", "program too large"),
    ("nested too deeply", "hierarchy too deep"),
)


def failure_kind(reason: str) -> str:
    """The kind of failure a reason names, for the summary's counts."""
    return next((kind for key, kind in KINDS if key in reason), "other")


def find_inputs(root: pathlib.Path) -> Iterator[pathlib.Path]:
    for dirpath, dirnames, filenames in os.walk(root):
        here = pathlib.Path(dirpath)
        if "result_after_merging.json" in filenames:
            dirnames.clear()  # a PartNet shape: its objs/ are parts, not inputs
            yield here
            continue
        dirnames.sort()
        for f in sorted(filenames):
            if f.endswith(".json") or f.lower().endswith(MESH_SUFFIXES):
                yield here / f


def _job(args: tuple[str, str, bool, str]) -> Outcome:
    from proc3d.diagnostics import PCGError

    try:
        return extract_one(*args)
    except PCGError as err:  # in a batch, one more failed file in the summary (and picklable)
        d = err.diagnostics[0]
        return Outcome(args[0], "failed", f"{d.code} {d.message}" + (f" ({d.help})" if d.help else ""))


def run_batch(
    root: pathlib.Path, out_root: pathlib.Path, jobs: int, symmetry: bool = True, style: str = "compact"
) -> list[Outcome]:
    inputs = list(find_inputs(root))
    todo: list[tuple[str, str, bool, str]] = []
    outcomes: list[Outcome] = []
    for src in inputs:
        rel = src.relative_to(root)
        out = out_root / (rel.with_suffix(".pcg") if src.is_file() else rel.parent / f"{rel.name}.pcg")
        mtime = max((p.stat().st_mtime for p in ([src, *src.rglob("*")] if src.is_dir() else [src])), default=0.0)
        if out.exists() and out.stat().st_mtime >= mtime:
            outcomes.append(Outcome(str(src), "skipped"))
            continue
        todo.append((str(src), str(out), symmetry, style))
    start = time.perf_counter()
    done = 0

    def progress() -> None:
        tty = sys.stderr.isatty()
        if not (tty or done % 100 == 0 or done == len(todo)):
            return
        width = 30
        filled = width * done // max(len(todo), 1)
        rate = done / max(time.perf_counter() - start, 1e-9)
        bar = f"[{'#' * filled}{'.' * (width - filled)}] {done}/{len(todo)}  {rate:.0f} shapes/s"
        print(("\r" + bar) if tty else bar, end="" if tty else "\n", file=sys.stderr)

    if jobs <= 1:
        for t in todo:
            outcomes.append(_job(t))
            done += 1
            progress()
    else:
        with ProcessPoolExecutor(jobs) as pool:
            for o in pool.map(_job, todo, chunksize=max(1, min(64, len(todo) // (jobs * 8) or 1))):
                outcomes.append(o)
                done += 1
                progress()
    if todo and sys.stderr.isatty():
        print(file=sys.stderr)
    return outcomes


def summary(outcomes: list[Outcome], seconds: float) -> str:
    written = [o for o in outcomes if o.status == "written"]
    failed = [o for o in outcomes if o.status == "failed"]
    skipped = [o for o in outcomes if o.status == "skipped"]
    lines = [
        f"extract: {len(written)} written, {len(skipped)} skipped (up to date), {len(failed)} failed,"
        f" in {seconds:.1f} s ({len(written) / max(seconds, 1e-9):.0f} shapes/s)"
    ]
    noted = [o for o in written if o.notes]
    if noted:
        lines.append(f"  {len(noted)} with notes (fallback boxes, unknown labels):")
        lines += [f"    {o.source}: {n}" for o in noted for n in o.notes]
    compact = [o for o in written if o.compacted]
    if compact:
        copies = sum(o.compacted for o in compact)
        measured = [o for o in compact if o.plain_chars]  # exact style measures the length it saves
        saved = sum(o.plain_chars - o.chars for o in measured)
        total = sum(o.plain_chars for o in measured)
        shorter = f", shorter by {saved} characters ({100 * saved / max(total, 1):.0f}%)" if measured else ""
        lines.append(f"  symmetry: {len(compact)} programs with {copies} boxes written as copies{shorter}")
    if failed:
        kinds: dict[str, int] = {}
        for o in failed:
            kinds[failure_kind(o.reason)] = kinds.get(failure_kind(o.reason), 0) + 1
        lines.append(
            "  failed: " + ", ".join(f"{n} {k}" for k, n in sorted(kinds.items(), key=lambda kv: (-kv[1], kv[0])))
        )
        lines += [f"    {o.source}: {o.reason}" for o in failed]
    return "\n".join(lines)
