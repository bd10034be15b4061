"""The stage functions: what one worker does with one unit of work, on any engine.

Each takes plain values and returns plain values (JSON-able dicts, PNG bytes), so it pickles to a
process pool or a Ray worker alike. What one item can cause (a file that does not parse, a program
that does not compile, a render that fails, an endpoint that refuses) comes back as
{"failed": reason} for that item; the rest of the unit, and the batch, go on.
"""

from __future__ import annotations

import base64
import json
import os
import pathlib
import shutil
import subprocess
import tempfile
from typing import Any

import numpy as np

from proc3d import __version__
from proc3d.dataset import describe as words
from proc3d.dataset.sample import settings
from proc3d.dataset.store import sha256

POINTS = 256  # surface samples per item for the near-duplicate measure (dedupe.py)
# In every key: pcgc's release (its extractor, compiler and evaluator make the results) and the
# format of the stages' results; a change of either recomputes the whole store.
VERSION = f"{__version__}/1"


def blender_release() -> str:
    """The Blender that renders, for the render key: its cached environment's name (bpy-5.0.1-…),
    the same on every machine, or the python that PROC3D_BLENDER_PYTHON names."""
    from proc3d.render import blender_python

    py = pathlib.Path(blender_python())
    return py.parents[1].name if len(py.parents) > 2 and py.parent.name == "bin" else str(py)


def reason_of(err: BaseException) -> str:
    """One line for the failures table: a diagnostic's code, place and message, or the error."""
    from proc3d.diagnostics import PCGError

    if isinstance(err, PCGError) and err.diagnostics:
        d = err.diagnostics[0]
        where = f" (line {d.span.line}:{d.span.col})" if d.span is not None else ""
        return f"{d.code} {d.message}{where}"
    text = (str(err).strip().splitlines() or [""])[-1]
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def source_unit(entries: list[tuple[str, str, int]], seed: int) -> list[dict[str, Any]]:
    """Each (path, shown, samples): the source (a .pcg program, or anything `pcgc extract` reads)
    as its programs, one per parameter setting, the first at the defaults. `shown` is its path below
    SRC: what an extracted program's first line names, so no program depends on where SRC lies."""
    return [_source(path, shown, samples, seed) for path, shown, samples in entries]


def _source(path: str, shown: str, samples: int, seed: int) -> dict[str, Any]:
    from proc3d.diagnostics import Source
    from proc3d.driver import check_source
    from proc3d.lang.rewrite import with_defaults

    try:
        text = pathlib.Path(path).read_text(encoding="utf-8") if path.endswith(".pcg") else _extract(path, shown)
        program = check_source(Source(text, os.path.basename(path)))
        texts = [with_defaults(text, s) if s else text for s in settings(list(program.params), text, samples, seed)]
    except Exception as err:  # unreadable, not UTF-8, PCGError, ExtractError: whatever a hostile file causes
        return {"failed": reason_of(err)}
    return {"programs": texts}


def _extract(path: str, shown: str) -> str:
    import dataclasses

    from proc3d.extract.batch import program_name
    from proc3d.extract.hierarchy import load
    from proc3d.extract.program import build

    src = pathlib.Path(path)
    return build(dataclasses.replace(load(src), source=shown), program_name(src)).text


def validate_unit(entries: list[tuple[str, str]]) -> list[dict[str, Any]]:
    """Each (file name, text): compiled and evaluated; its facts, size, canonical hashes and surface
    samples (for the duplicate measures of dedupe.py), or why it cannot be used."""
    return [_validate(name, text) for name, text in entries]


def _validate(name: str, text: str) -> dict[str, Any]:
    from proc3d.diagnostics import Source
    from proc3d.driver import check_source
    from proc3d.geometry.evaluate import evaluate
    from proc3d.lang.formatter import format_source
    from proc3d.optional import require

    try:
        program = check_source(Source(text, name))  # a program's name is its file's: the category
        tm: Any = evaluate(program).to_trimesh()
        if len(tm.faces) == 0 or not tm.area > 0:
            return {"failed": "the program makes no surface at its defaults"}
        trimesh = require("trimesh", "pcgc dataset build")
        points = np.asarray(trimesh.sample.sample_surface(tm, POINTS, seed=0)[0], dtype=np.float64)
        lo, hi = tm.bounds
        canonical = format_source(text)
    except Exception as err:  # PCGError, or whatever a program makes the evaluator or trimesh do
        return {"failed": reason_of(err)}
    return {
        "facts": words.facts(program, text),
        "size": [float(f"{x:.4g}") for x in (hi - lo)],
        "exact": sha256(_code(canonical).encode()),
        "structure": sha256(_structure(_code(canonical)).encode()),
        "points": np.round(points, 5).tolist(),
    }


def _structure(canonical: str) -> str:
    """The program with its numbers taken out: programs alike up to their numbers share it."""
    import re

    return re.sub(r"(?<![\w.])\d+(\.\d*)?([eE][-+]?\d+)?", "#", canonical)


def _code(canonical: str) -> str:
    """The formatted program without its comment lines: an extracted program's first lines name
    its file, which must not make two copies of one shape different."""
    return "\n".join(line for line in canonical.splitlines() if not line.lstrip().startswith("#"))


def render_unit(entries: list[tuple[str, str]], views: int, size: int, timeout: float) -> list[dict[str, Any]]:
    """Each (key, text) rendered by Blender's Workbench into one PNG of `views` tiles of
    size×size pixels; one Blender process for the whole unit. If Blender stops before the end (a
    crash, a timeout), the first program without its image is blamed and the rest go on in a new
    Blender, so one bad program costs only itself."""
    from proc3d.backends.blender_graph import blender_graph
    from proc3d.dataset.stopping import on_stop
    from proc3d.diagnostics import Source
    from proc3d.driver import check_source

    results: list[dict[str, Any]] = [{} for _ in entries]
    # A worker stopped mid-render removes the folder (its Blender dies with it: die_with_parent).
    with tempfile.TemporaryDirectory(prefix="pcgc-render-") as tmp, on_stop(lambda: shutil.rmtree(tmp, True)):
        todo: list[tuple[int, dict[str, Any]]] = []
        for i, (_, text) in enumerate(entries):
            try:
                todo.append(
                    (i, {"graph": blender_graph(check_source(Source(text, "item.pcg"))), "out": f"{tmp}/{i}.png"})
                )
            except Exception as err:
                results[i] = {"failed": reason_of(err)}
        while todo:
            why = _blender(tmp, [shot for _, shot in todo], views, size, timeout)
            missing = []
            for i, shot in todo:
                out = str(shot["out"])
                if os.path.isfile(out + ".err"):
                    lines = pathlib.Path(out + ".err").read_text(encoding="utf-8").strip().splitlines()
                    results[i] = {"failed": f"render failed: {lines[-1] if lines else 'no reason'}"}
                elif os.path.isfile(out):
                    results[i] = {"png": pathlib.Path(out).read_bytes()}
                else:
                    missing.append((i, shot))
            if missing:
                results[missing[0][0]] = {"failed": why or "Blender wrote no image"}
            todo = missing[1:]
    return results


def _blender(tmp: str, shots: list[dict[str, Any]], views: int, size: int, timeout: float) -> str:
    """Run Blender on `shots`; why it stopped early ("" when it did not)."""
    from proc3d.llm.local import die_with_parent
    from proc3d.render import _ROOT, blender_python

    job = os.path.join(tmp, "job.json")
    with open(job, "w", encoding="utf-8") as fh:
        json.dump({"shots": shots, "views": views, "width": size, "height": size}, fh)

    def child() -> None:
        # Blender stops with its worker: on Ctrl+C (the pool's workers ignore SIGINT, which a child
        # would inherit) and when a pool or Ray stops the worker itself.
        import signal

        signal.signal(signal.SIGINT, signal.SIG_DFL)
        die_with_parent()

    try:
        run = subprocess.run(
            [blender_python(), str(_ROOT / "blender_runner.py"), "--render-each", job],
            capture_output=True,
            text=True,
            timeout=timeout * len(shots),
            preexec_fn=child,
        )
    except subprocess.TimeoutExpired:
        return f"Blender did not finish within {timeout:g} s a program"
    except (OSError, subprocess.SubprocessError) as err:
        return f"Blender could not run: {reason_of(err)}"
    tail = (run.stderr or run.stdout).strip().splitlines()[-1:]
    return f"Blender stopped ({run.returncode}): {tail[0] if tail else 'no output'}"


def caption_unit(png: bytes, prompt: str, endpoint: Any, max_tokens: int) -> dict[str, Any]:
    """A caption of the image from an OpenAI-compatible vision endpoint, the image in the message."""
    from proc3d.llm.client import Client

    url = "data:image/png;base64," + base64.b64encode(png).decode("ascii")
    message = {
        "role": "user",
        "content": [{"type": "text", "text": prompt}, {"type": "image_url", "image_url": {"url": url}}],
    }
    return _ask(lambda: Client(endpoint).chat([message], max_tokens), "caption")


def instruct_unit(prompt: str, endpoint: Any, max_tokens: int) -> dict[str, Any]:
    """One instruction from a text endpoint."""
    from proc3d.llm.client import Client

    return _ask(lambda: Client(endpoint).chat([{"role": "user", "content": prompt}], max_tokens), "instruction")


def _ask(call: Any, what: str) -> dict[str, Any]:
    try:
        c = call()
    except Exception as err:  # PCG600-PCG611: unreachable, refused, timed out, rate limited
        return {"failed": reason_of(err)}
    if c.cut:
        return {"failed": f"the {what} was cut at the token limit ({c.tokens} tokens): the model did not stop"}
    text = words.clean_reply(c.text)
    if text is None:
        return {"failed": f"the {what} is empty or not text: {c.text[:60]!r}"}
    return {"text": text, "tokens": c.tokens, "prompt_tokens": c.prompt_tokens}
