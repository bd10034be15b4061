"""`pcgc render`: a shaded picture of a program, made by Blender's Workbench engine (headless bpy).

Blender builds the program's own node graph (proc3d.backends.blender_graph) and renders it from
`views` directions around the shape, tiled into one PNG (the multi-view sheet the paper's data
pipeline renders for captioning). Blender runs from its cached environment, tools/blender_env.sh.
"""

from __future__ import annotations

import contextlib
import json
import os
import pathlib
import subprocess
import tempfile
from collections.abc import Callable, Mapping

from proc3d.backends.blender_graph import blender_graph
from proc3d.diagnostics import Diagnostics, PCGError, Source
from proc3d.ir.core import Program, Value
from proc3d.output import output_file, scratch_file

_ROOT = pathlib.Path(__file__).resolve().parent


def blender_python() -> str:
    """The Blender environment's python, set up on first use (tools/blender_env.sh); an OSError
    (environments.Unavailable) says why it cannot be."""
    from proc3d.environments import environment_python

    return environment_python("PROC3D_BLENDER_PYTHON", "blender_env.sh")


def render(
    program: Program,
    out_path: str,
    values: Mapping[str, Value] | None = None,
    views: int = 1,
    size: tuple[int, int] = (640, 480),
    more: tuple[Program, ...] = (),
) -> None:
    """`views` pictures of the program around it, tiled; with `more`, a gallery: each program's
    views in turn (at its defaults; `values` are the first program's)."""

    def shot(p: Program, vals: Mapping[str, Value]) -> dict[str, object]:
        setting = {k: list(v) if isinstance(v, tuple) else v for k, v in vals.items()}
        return {"graph": blender_graph(p), "setting": setting}

    job = {
        "graphs": [shot(program, values or {}), *(shot(p, {}) for p in more)],
        "views": views,
        "width": size[0],
        "height": size[1],
    }
    # The job (a large program's graph can be megabytes) follows the output files' naming, so a
    # killed run's copy is removed by a later one (proc3d.output).
    with scratch_file(tempfile.gettempdir(), ".json") as job_path:
        with open(job_path, "w", encoding="utf-8") as fh:
            json.dump(job, fh)
        _blender_to_file(
            program,
            lambda out: [str(_ROOT / "blender_runner.py"), "--render", job_path, out],
            out_path,
            "render the program",
        )


def save_blend(program: Program, script: str, out_path: str) -> None:
    """Run a generated Blender script in Blender and save the result as a .blend, whole or not at all."""
    with scratch_file(tempfile.gettempdir(), ".py") as script_path:
        with open(script_path, "w", encoding="utf-8") as fh:
            fh.write(script)
        _blender_to_file(
            program, lambda out: [script_path, "--", "--empty", "--blend", out], out_path, "run the script"
        )


def _blender_to_file(program: Program, args: Callable[[str], list[str]], out_path: str, what: str) -> None:
    """Run Blender to write a file: into a temporary file beside `out_path`, renamed only when
    Blender succeeded, so the output is whole or not there (PCG310 says why)."""
    hint = "check the Blender environment: tools/blender_env.sh, or PROC3D_BLENDER_PYTHON"
    with output_file(out_path, os.path.splitext(out_path)[1]) as tmp:
        try:
            run = subprocess.run([blender_python(), *args(tmp)], capture_output=True, text=True, timeout=600)
        except (OSError, subprocess.SubprocessError) as err:  # no such python, a failed set-up, a timeout
            d = Diagnostics(program.source)
            d.error("PCG310", f"Blender could not {what}: {err}", None, hint)
            raise PCGError(d.items, program.source) from None
        finally:
            # Saving over a file, Blender keeps the old one as NAME1 (its save_version backup):
            # here that is only the empty temporary file, which must not be left beside the output.
            with contextlib.suppress(FileNotFoundError):
                os.remove(tmp + "1")
        if run.returncode != 0 or not os.path.isfile(tmp) or not os.path.getsize(tmp):
            d = Diagnostics(program.source)
            tail = (run.stderr or run.stdout).strip().splitlines()[-1:] or ["no output"]
            d.error("PCG310", f"Blender could not {what}: {tail[0]}", None, hint)
            raise PCGError(d.items, program.source)


__all__ = ["Source", "blender_python", "render", "save_blend"]
