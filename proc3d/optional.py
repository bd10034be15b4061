"""Optional libraries: the extras of pyproject.toml, imported only where they are used.

`require(module, for_=...)` imports one, or raises a coded diagnostic that names the extra to
install: PCG330 (usd), PCG331 (mesh), PCG332 (llm), PCG334 (serve), PCG335 (ray). A library that
is installed but fails to import (one of its own dependencies missing, a binary that does not
load) is PCG333, with the reason.
Every import of an optional library goes through here, so a core install (lark, jinja2, numpy)
gets a diagnostic instead of a traceback wherever it reaches for more.
"""

from __future__ import annotations

import dataclasses
import importlib
from types import ModuleType

from proc3d.diagnostics import Diagnostic, PCGError, Source, Span

# import name -> (distribution, extra); tests/test_optional_deps.py checks these against pyproject.toml.
EXTRAS: dict[str, tuple[str, str]] = {
    "trimesh": ("trimesh", "mesh"),
    "manifold3d": ("manifold3d", "mesh"),
    "pygltflib": ("pygltflib", "mesh"),
    "pxr": ("usd-core", "usd"),
    "openai": ("openai", "llm"),
    "bm25s": ("bm25s", "llm"),
    "matplotlib": ("matplotlib", "llm"),
    "starlette": ("starlette", "serve"),
    "uvicorn": ("uvicorn", "serve"),
    "websockets": ("websockets", "serve"),
    "ray": ("ray", "ray"),
}
CODES = {"usd": "PCG330", "mesh": "PCG331", "llm": "PCG332", "serve": "PCG334", "ray": "PCG335"}
BROKEN = "PCG333"


class MissingLibraryError(PCGError):
    """A PCGError whose cause is a missing or broken optional library."""

    def at(self, span: Span | None, source: Source | None) -> MissingLibraryError:
        """The same diagnostics pointing at the node that needed the library."""
        return MissingLibraryError([dataclasses.replace(d, span=span) for d in self.diagnostics], source)


def require(module: str, for_: str, *, alternative: str | None = None, source: Source | None = None) -> ModuleType:
    """Import `module` (dotted names too: "matplotlib.pyplot") for `for_` ("the gltf target")."""
    top = module.partition(".")[0]
    dist, extra = EXTRAS[top]
    install = f"pip install 'proc3d[{extra}]'"
    try:
        importlib.import_module(top)  # first: whether the library is there at all
        return importlib.import_module(module)
    except ModuleNotFoundError as err:
        if err.name != top:  # the library is there; something it imports is not
            raise _broken(for_, dist, extra, f"No module named '{err.name}'", source) from None
        hint = f"install it with {install}" + (f", or {alternative}" if alternative else "")
        raise MissingLibraryError([Diagnostic(CODES[extra], f"{for_} needs {dist}", None, hint)], source) from None
    except Exception as err:  # an installed library can fail in many ways: ImportError, OSError from a .so, …
        reason = (str(err).strip().splitlines() or [type(err).__name__])[0]
        raise _broken(for_, dist, extra, reason, source) from None


def _broken(for_: str, dist: str, extra: str, reason: str, source: Source | None) -> MissingLibraryError:
    message = f"{for_} needs {dist}, which is installed but does not import: {reason}"
    hint = f"reinstall it with its dependencies: pip install --force-reinstall {dist} (of the {extra} extra)"
    return MissingLibraryError([Diagnostic(BROKEN, message, None, hint)], source)
