"""Every target's output for a golden program, in the form its snapshot keeps.

Text targets are kept whole. A binary or bulky mesh file (glb, stl, ply, obj) is kept as its
SHA-256 and size: any change to its bytes changes the snapshot, and the mesh itself is checked by
the fidelity matrix. glTF JSON is kept whole except its embedded buffer, replaced by its SHA-256.
A target that refuses a program by design keeps its rendered diagnostic.

    python tests/golden_outputs.py OUTDIR   # writes them all (the determinism test runs it twice)
"""

from __future__ import annotations

import hashlib
import json
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
TARGETS = ("ir", "blender", "infinigen", "usd", "openscad", "gltf", "glb", "stl", "ply", "obj")
EXTENSIONS = {"ir": "pcgir", "blender": "py", "infinigen": "py", "usd": "usda", "openscad": "scad", "gltf": "json"}


def corpus() -> list[pathlib.Path]:
    return sorted(
        [*(ROOT / "examples").glob("*.pcg"), *(ROOT / "tests" / "golden").glob("*.pcg")], key=lambda p: p.stem
    )


def digest(data: bytes) -> str:
    return f"sha256 {hashlib.sha256(data).hexdigest()}, {len(data)} bytes\n"


def output(path: pathlib.Path, target: str) -> tuple[str, str]:
    """(file extension, snapshot text) of one program in one target."""
    from proc3d.diagnostics import PCGError, Source
    from proc3d.driver import check_source, compile_program
    from proc3d.ir.text import print_program

    source = Source(path.read_text(encoding="utf-8"), path.name)
    if target == "ir":  # the IR after the passes, parameters kept
        return "pcgir", print_program(check_source(source))
    try:
        _, out = compile_program(source, target)
    except PCGError as err:
        return "txt", err.render()
    if target == "gltf":
        doc = json.loads(out)
        for buf in doc.get("buffers", []):
            buf["uri"] = digest(buf["uri"].encode()).strip()
        return "json", json.dumps(doc, indent=1, sort_keys=True) + "\n"
    if target in EXTENSIONS:
        return EXTENSIONS[target], str(out)
    return "txt", digest(out if isinstance(out, bytes) else out.encode())


def write_all(outdir: pathlib.Path) -> None:
    outdir.mkdir(parents=True, exist_ok=True)
    for path in corpus():
        for target in TARGETS:
            ext, text = output(path, target)
            (outdir / f"{path.stem}.{target}.{ext}").write_text(text, encoding="utf-8")


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    write_all(pathlib.Path(sys.argv[1]))
