"""The heavy environments pcgc runs in their own python: Blender (the bpy wheel), the embedded model
(llama-cpp-python) and the fine-tuning stack (torch). Each is set up on first use by its
tools/NAME_env.sh, which caches it outside the checkout by its pinned versions and prints its
python last, or is named by an environment variable."""

from __future__ import annotations

import os
import pathlib
import subprocess

_TOOLS = pathlib.Path(__file__).resolve().parent.parent / "tools"


class EnvironmentUnavailableError(OSError):
    """The environment cannot be set up; the message is one line that says why. An OSError, as a
    python that is not there is, so a caller's handler for running it catches this too."""


def environment_python(variable: str, script: str) -> str:
    """The python that `variable` names, or the one tools/`script` sets up (quick once cached)."""
    named = os.environ.get(variable)
    if named:
        return named
    path = _TOOLS / script
    if not path.exists():
        why = f"tools/{script} is not there (pcgc runs from an installed copy): set {variable}"
        raise EnvironmentUnavailableError(why)
    out = subprocess.run([str(path)], capture_output=True, text=True)
    if out.returncode != 0:
        lines = out.stderr.strip().splitlines() or [f"tools/{script} failed"]
        # The set-up's smoke run says why in one line ("... smoke run FAILED: the completion was
        # killed by signal SIGSEGV ..."); otherwise the last line is pip's or cmake's reason.
        raise EnvironmentUnavailableError(next((line for line in lines if "smoke run FAILED" in line), lines[-1]))
    return out.stdout.strip().splitlines()[-1]
