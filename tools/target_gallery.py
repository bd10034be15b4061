"""One program in every target, side by side: each target's source and a picture of what that
target's own tool made of it. Writes docs/images/targets/ and the gallery section of docs/targets.md.

    python tools/target_gallery.py [examples/table.pcg]

Each picture comes from the target's real tool, then Blender's Workbench draws the result the same
way: the Blender script run by Blender 5.0.1, the Infinigen code run by infinigen 1.15.5 on
Blender 4.2.0 (their meshes saved as OBJ), the OpenSCAD model rendered to STL by openscad, the
.usda read by Blender's USD importer, the .glb by its glTF importer.
"""

from __future__ import annotations

import json
import pathlib
import shutil
import subprocess
import sys
import tempfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
START, END = "<!-- gallery:start -->", "<!-- gallery:end -->"
LANG = {"blender": "python", "infinigen": "python", "openscad": "openscad", "usd": "usda", "gltf": "json"}


def env_python(script: str) -> str:
    done = subprocess.run([str(ROOT / "tools" / script)], capture_output=True, text=True, check=True)
    return done.stdout.strip().splitlines()[-1]


def run_script(python: str, script: pathlib.Path, kind: str, out: pathlib.Path) -> pathlib.Path:
    """The mesh a generated script builds in Blender, saved as OBJ."""
    import trimesh

    jobs = out / f"{kind}.json"
    jobs.write_text(json.dumps([{"script": str(script), "kind": kind, "settings": [{}]}]))
    res = out / f"{kind}_out"
    runner = str(ROOT / "proc3d" / "blender_runner.py")
    subprocess.run([python, runner, "--scripts", str(jobs), str(res)], check=True, capture_output=True, timeout=900)
    data = np.load(res / "0_0.npz")
    sizes, corners = data["face_sizes"], data["corners"]
    tris, start = [], 0
    for n in sizes.tolist():  # fans: the faces here are convex
        tris += [[corners[start], corners[start + k], corners[start + k + 1]] for k in range(1, n - 1)]
        start += n
    path = out / f"{kind}.obj"
    trimesh.Trimesh(data["vertices"], np.array(tris), process=False).export(str(path))
    return path


def main(argv: list[str]) -> int:
    from proc3d.diagnostics import Source
    from proc3d.driver import compile_program
    from proc3d.output import write_output

    program = pathlib.Path(argv[0]) if argv else ROOT / "examples" / "table.pcg"
    source = Source(program.read_text(encoding="utf-8"), program.name)
    images = ROOT / "docs" / "images" / "targets"
    images.mkdir(parents=True, exist_ok=True)
    texts: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = pathlib.Path(tmp_name)
        meshes: dict[str, pathlib.Path] = {}
        for target in LANG:
            _, out = compile_program(source, target)
            texts[target] = str(out)
        for target, python in (("blender", "blender_env.sh"), ("infinigen", "infinigen_env.sh")):
            script = tmp / f"{target}.py"
            script.write_text(texts[target])
            meshes[target] = run_script(env_python(python), script, target, tmp)
        scad = tmp / "model.scad"
        scad.write_text(texts["openscad"])
        meshes["openscad"] = tmp / "openscad.stl"
        subprocess.run(["openscad", "-o", str(meshes["openscad"]), str(scad)], check=True, capture_output=True)
        meshes["usd"] = tmp / "usd.usda"
        meshes["usd"].write_text(texts["usd"])
        _, glb = compile_program(source, "glb")
        meshes["gltf"] = tmp / "gltf.glb"
        meshes["gltf"].write_bytes(glb if isinstance(glb, bytes) else glb.encode())
        job = tmp / "render.json"
        job.write_text(
            json.dumps({"files": [str(p) for p in meshes.values()], "views": 1, "width": 480, "height": 360})
        )
        shots = tmp / "shots"
        shots.mkdir()
        runner = str(ROOT / "proc3d" / "blender_runner.py")
        subprocess.run([env_python("blender_env.sh"), runner, "--render-files", str(job), str(shots)], check=True)
        for target, mesh in meshes.items():
            shutil.copy(shots / f"{mesh.name}.png", images / f"{program.stem}-{target}.png")

    texts["gltf"] = json.dumps(_without_buffers(json.loads(texts["gltf"])), indent=1)
    rows = [f"| `{t}` | ![{t}](images/targets/{program.stem}-{t}.png) |" for t in LANG]
    blocks = [
        f"<details><summary><code>{t}</code>: the whole output</summary>\n\n"
        f"```{LANG[t]}\n{texts[t].rstrip()}\n```\n\n</details>"
        for t in LANG
    ]
    section = "\n".join(
        [
            START,
            f"`{program.relative_to(ROOT)}` in every target, drawn from what each target's own tool made of it",
            "(written by `python tools/target_gallery.py`):",
            "",
            "| target | the result in its tool |",
            "|---|---|",
            *rows,
            "",
            *blocks,
            END,
        ]
    )
    doc_path = ROOT / "docs" / "targets.md"
    doc = doc_path.read_text(encoding="utf-8")
    head, _, rest = doc.partition(START)
    tail = (
        rest.partition(END)[2] if rest else "\n" + doc.partition("\n## blender")[1] + doc.partition("\n## blender")[2]
    )
    if not rest:  # first run: the gallery goes before the per-target sections
        head = doc.partition("\n## blender")[0] + "\n\n"
    write_output(str(doc_path), head + section + tail)
    print(f"wrote {doc_path.relative_to(ROOT)} and {len(LANG)} pictures in {images.relative_to(ROOT)}")
    return 0


def _without_buffers(doc: dict[str, object]) -> dict[str, object]:
    for buf in doc.get("buffers", []):  # type: ignore[attr-defined]
        buf["uri"] = f"data:application/octet-stream;base64,… ({len(buf['uri'])} characters)"
    return doc


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
