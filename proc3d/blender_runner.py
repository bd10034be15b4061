"""Runs inside Blender's Python (the bpy wheel): builds graphs, evaluates them, saves the meshes.

    python blender_runner.py JOBS.json OUTDIR
    python blender_runner.py --bench JOBS.json RESULTS.json   (edit latency; see tools/bench_edit.py)
    python blender_runner.py --render JOB.json OUT.png        (`pcgc render`)
    python blender_runner.py --render-each JOB.json           (`pcgc dataset build`: a PNG per program)

JOBS.json is a list of {"graph": <blender_graph(...)>, "settings": [{param: value, ...}, ...]}.
For job i and setting j it writes OUTDIR/i_j.npz (vertices float64 N×3, face_sizes, corners) or
OUTDIR/i_j.err with the error text. One process serves a whole batch: starting Blender is the
expensive part. Only bpy, json and numpy are imported here: proc3d's own packages are not
installed in Blender's environment.
"""

from __future__ import annotations

import json
import os
import sys
import traceback
from typing import Any

import blender_support as bs  # beside this file; Blender's Python has no proc3d package
import numpy as np


def build(bpy: Any, graph: dict[str, Any]) -> Any:
    """Build a `blender_graph(...)` description with the same helpers the generated scripts use."""
    bs.require_version()
    group = bs.new_group(graph["name"])
    for p in graph["params"]:
        bs.add_input(group, p["name"], p["socket_type"], p["default"], p["min"], p["max"], p["description"])
    bs.add_output(group)
    gin = bs.new_node(group, "NodeGroupInput", "", (-300.0, 0.0))
    gout = bs.new_node(group, "NodeGroupOutput", "", (300.0, 0.0))
    made: dict[str, Any] = {}
    for n in graph["nodes"]:
        node = bs.new_node(group, n["idname"], n["label"], (0.0, 0.0))
        for p in n["props"]:
            bs.set_prop(node, p["prop"], p["value"], p.get("menu"), p.get("label"))
        multi: dict[str | int, list[tuple[Any, str | int]]] = {}
        for i in n["inputs"]:
            if "value" in i:
                bs.set_input(node, i["socket"], i["value"])
            elif "param" in i:
                bs.link(group, gin, i["param"], node, i["socket"])
            elif i.get("if_present"):
                bs.link_if_present(group, made[i["link"]], i["output"], node, i["socket"])
            elif bs.input_socket(node, i["socket"]).is_multi_input:
                multi.setdefault(i["socket"], []).append((made[i["link"]], i["output"]))
            else:
                bs.link(group, made[i["link"]], i["output"], node, i["socket"])
        for key, sources in multi.items():
            bs.link_all(group, sources, node, key)
        made[n["id"]] = node
    out = graph["output"]
    if "param" in out:
        bs.link(group, gin, out["param"], gout, 0)
    elif out:
        bs.link(group, made[out["link"]], out["output"], gout, 0)
    return group


def evaluate(bpy: Any, group: Any, settings: list[dict[str, Any]]) -> list[dict[str, Any]]:
    obj = bs.add_object(group, group.name)
    return evaluate_object(bpy, obj, obj.modifiers["PCG"], settings)


def evaluate_object(bpy: Any, obj: Any, mod: Any, settings: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each setting through the modifier (`mod[identifier] = value`, `update_tag`), then the mesh."""
    group = mod.node_group
    inputs = [
        i
        for i in group.interface.items_tree
        if i.item_type == "SOCKET" and i.in_out == "INPUT" and hasattr(i, "default_value")  # not Geometry
    ]
    ids = {item.name: item.identifier for item in inputs}
    defaults = {item.name: item.default_value for item in inputs}
    results = []
    for setting in settings:
        # Each setting is absolute: parameters it does not name are at their defaults.
        for name, value in {**defaults, **setting}.items():
            mod[ids[name]] = tuple(value) if isinstance(value, list) else value
        obj.update_tag()
        depsgraph = bpy.context.evaluated_depsgraph_get()
        ev = obj.evaluated_get(depsgraph)
        m = ev.to_mesh()
        verts = np.empty(len(m.vertices) * 3, dtype=np.float32)
        m.vertices.foreach_get("co", verts)
        sizes = np.empty(len(m.polygons), dtype=np.int64)
        m.polygons.foreach_get("loop_total", sizes)
        corners = np.empty(len(m.loops), dtype=np.int64)
        m.loops.foreach_get("vertex_index", corners)
        edges = np.empty(len(m.edges) * 2, dtype=np.int64)
        m.edges.foreach_get("vertices", edges)
        results.append(
            {
                "vertices": verts.reshape(-1, 3).astype(np.float64),
                "face_sizes": sizes,
                "corners": corners,
                "edges": edges.reshape(-1, 2),
            }
        )
        ev.to_mesh_clear()
    return results


def bench(bpy: Any, group: Any, param: str, values: list[Any]) -> dict[str, Any]:
    """What a viewer does per edit: set the modifier input, tag, evaluate, read the vertices."""
    import statistics
    import time

    def read() -> int:
        ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
        m = ev.to_mesh()
        verts = np.empty(len(m.vertices) * 3, dtype=np.float32)
        m.vertices.foreach_get("co", verts)
        ev.to_mesh_clear()
        return len(verts) // 3

    colds = []
    for _ in range(5):  # cold: a new object each time; the median of five
        mesh = bpy.data.meshes.new(group.name)
        obj = bpy.data.objects.new(group.name, mesh)
        bpy.context.scene.collection.objects.link(obj)
        mod = obj.modifiers.new("PCG", "NODES")
        t0 = time.perf_counter()
        mod.node_group = group
        obj.update_tag()
        count = read()
        colds.append(time.perf_counter() - t0)
    cold = statistics.median(colds)
    ident = next(i.identifier for i in group.interface.items_tree if i.item_type == "SOCKET" and i.name == param)
    edits = []
    for v in values:
        t = time.perf_counter()
        mod[ident] = v
        obj.update_tag()
        read()
        edits.append(time.perf_counter() - t)
    return {"cold": cold, "edits": edits, "vertices": count}


def render(bpy: Any, job: dict[str, Any], out_path: str) -> None:
    """Workbench renders of each program's evaluated object from `views` directions, all tiled into
    one PNG: one program's views around it, or a gallery of programs (`graphs`), a tile each."""
    import math

    shots = job.get("graphs") or [{"graph": job["graph"], "setting": job["setting"]}]
    tiles = []
    for i, shot in enumerate(shots):
        tiles += _views(bpy, shot["graph"], shot["setting"], job, f"{out_path}.{i}")
    cols = math.ceil(math.sqrt(len(tiles)))
    rows = math.ceil(len(tiles) / cols)
    h, w = tiles[0].shape[:2]
    sheet = np.ones((rows * h, cols * w, 4), dtype=np.float32)
    for k, tile in enumerate(tiles):
        r, c = divmod(k, cols)
        y0 = (rows - 1 - r) * h  # Blender's pixel rows start at the bottom
        sheet[y0 : y0 + h, c * w : (c + 1) * w] = tile
    out = bpy.data.images.new("sheet", width=cols * w, height=rows * h, alpha=True)
    out.pixels.foreach_set(sheet.ravel())
    out.filepath_raw = out_path
    out.file_format = "PNG"
    out.save()
    bpy.data.images.remove(out)


def render_each(bpy: Any, job: dict[str, Any]) -> None:
    """`render` of each program in `shots` to its own PNG (`pcgc dataset build`'s render stage): one
    Blender for a batch of programs, and one program's failure is its own (OUT.err beside it)."""
    for shot in job["shots"]:
        try:
            # Saved under another name, then renamed: a Blender killed mid-save leaves no PNG
            # that looks whole.
            part = shot["out"] + ".part.png"
            render(bpy, {**job, "graphs": [{"graph": shot["graph"], "setting": {}}]}, part)
            os.replace(part, shot["out"])
        except Exception:
            with open(shot["out"] + ".err", "w", encoding="utf-8") as fh:
                fh.write(traceback.format_exc())


def _views(bpy: Any, graph: dict[str, Any], setting: dict[str, Any], job: dict[str, Any], base: str) -> list[Any]:
    bpy.ops.wm.read_factory_settings(use_empty=True)  # no default cube, camera or light
    scene = bpy.context.scene
    group = build(bpy, graph)
    mesh = bpy.data.meshes.new(group.name)
    obj = bpy.data.objects.new(group.name, mesh)
    scene.collection.objects.link(obj)
    mod = obj.modifiers.new("PCG", "NODES")
    mod.node_group = group
    ids = {i.name: i.identifier for i in group.interface.items_tree if i.item_type == "SOCKET" and i.in_out == "INPUT"}
    for name, value in setting.items():
        mod[ids[name]] = tuple(value) if isinstance(value, list) else value
    obj.update_tag()
    return _shoot(bpy, [obj], job, base)


def render_files(bpy: Any, job: dict[str, Any], out_dir: str) -> None:
    """Each mesh file (what a target's own tool made: STL, OBJ, glTF, USD) imported by Blender's
    importer and drawn like `render`, one PNG each, named after the file."""
    importers = {
        ".stl": lambda f: bpy.ops.wm.stl_import(filepath=f),
        ".obj": lambda f: bpy.ops.wm.obj_import(filepath=f, up_axis="Z", forward_axis="Y"),
        ".glb": lambda f: bpy.ops.import_scene.gltf(filepath=f),
        ".usda": lambda f: bpy.ops.wm.usd_import(filepath=f),
    }
    for path in job["files"]:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        importers[os.path.splitext(path)[1]](path)
        objs = [o for o in bpy.context.scene.objects if o.type == "MESH"]
        tile = _shoot(bpy, objs, job, os.path.join(out_dir, "shot"))[0]
        out = bpy.data.images.new("tile", width=tile.shape[1], height=tile.shape[0], alpha=True)
        out.pixels.foreach_set(tile.ravel())
        out.filepath_raw = os.path.join(out_dir, os.path.basename(path) + ".png")
        out.file_format = "PNG"
        out.save()


def _shoot(bpy: Any, objs: list[Any], job: dict[str, Any], base: str) -> list[Any]:
    import math

    import mathutils

    scene = bpy.context.scene
    depsgraph = bpy.context.evaluated_depsgraph_get()
    corners = [o.evaluated_get(depsgraph).matrix_world @ mathutils.Vector(c) for o in objs for c in o.bound_box]
    lo = mathutils.Vector([min(c[i] for c in corners) for i in range(3)])
    hi = mathutils.Vector([max(c[i] for c in corners) for i in range(3)])
    center = (lo + hi) / 2
    radius = max((hi - lo).length / 2, 1e-3)

    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x, scene.render.resolution_y = job["width"], job["height"]
    scene.render.film_transparent = False
    scene.display.shading.light = "STUDIO"
    scene.display.shading.color_type = "SINGLE"
    scene.display.shading.single_color = (0.8, 0.55, 0.35)
    scene.display.shading.show_cavity = True
    scene.display.shading.show_object_outline = True
    scene.display.shading.background_type = "VIEWPORT"
    scene.display.shading.background_color = (1.0, 1.0, 1.0)
    cam_data = bpy.data.cameras.new("camera")
    cam = bpy.data.objects.new("camera", cam_data)
    scene.collection.objects.link(cam)
    scene.camera = cam
    fov = cam_data.angle
    distance = radius / math.sin(fov / 2) * 1.1
    views = job["views"]
    tiles = []
    for k in range(views):
        azimuth = math.radians(-60 + 360 * k / views)
        elevation = math.radians(25)
        direction = mathutils.Vector(
            (math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth), math.sin(elevation))
        )
        cam.location = center + direction * distance
        cam.rotation_euler = (-direction).to_track_quat("-Z", "Y").to_euler()
        cam_data.clip_end = distance * 4
        path = f"{base}.view{k}.png"
        scene.render.filepath = path
        bpy.ops.render.render(write_still=True)
        img = bpy.data.images.load(path)
        px = np.empty(img.size[0] * img.size[1] * 4, dtype=np.float32)
        img.pixels.foreach_get(px)
        tiles.append(px.reshape(img.size[1], img.size[0], 4))
        bpy.data.images.remove(img)
        os.remove(path)
    return tiles


def run_script(bpy: Any, job: dict[str, Any]) -> list[dict[str, Any]]:
    """Run a generated script (blender or infinigen target) as a user would, then evaluate it."""
    with open(job["script"], encoding="utf-8") as fh:
        code = compile(fh.read(), job["script"], "exec")
    namespace: dict[str, Any] = {"__name__": "pcgc_generated"}
    exec(code, namespace)  # the code under test: pcgc's own output
    if job["kind"] == "blender":
        obj = namespace["main"]([])
        mod = obj.modifiers["PCG"]
    else:
        mesh = bpy.data.meshes.new(namespace["GROUP_NAME"])
        obj = bpy.data.objects.new(namespace["GROUP_NAME"], mesh)
        bpy.context.scene.collection.objects.link(obj)
        mod = namespace["apply"](obj)
    return evaluate_object(bpy, obj, mod, job["settings"])


def run_batch(jobs: list[dict[str, Any]], outdir: str, make: Any, fresh: Any = None) -> None:
    """Results (or the error) of each job's settings as OUTDIR/i_j.npz (or .err); one failure stops
    only its own job."""
    os.makedirs(outdir, exist_ok=True)
    for i, job in enumerate(jobs):
        if fresh is not None:
            fresh()
        try:
            results = make(job)
        except BaseException:  # a generated script's SystemExit is a result too
            for j in range(len(job["settings"])):
                with open(os.path.join(outdir, f"{i}_{j}.err"), "w", encoding="utf-8") as fh:
                    fh.write(traceback.format_exc())
            continue
        for j, r in enumerate(results):
            np.savez(os.path.join(outdir, f"{i}_{j}.npz"), **r)


def _load(path: str) -> Any:
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def main(argv: list[str]) -> int:
    import bpy

    mode = argv[0] if argv[0].startswith("--") else "--graphs"
    args = argv[1:] if mode != "--graphs" else argv
    if mode == "--scripts":
        fresh = lambda: bpy.ops.wm.read_factory_settings(use_empty=True)  # noqa: E731
        run_batch(_load(args[0]), args[1], lambda job: run_script(bpy, job), fresh)
    elif mode == "--render":
        render(bpy, _load(args[0]), args[1])
    elif mode == "--render-each":
        render_each(bpy, _load(args[0]))
    elif mode == "--render-files":
        render_files(bpy, _load(args[0]), args[1])
    elif mode == "--bench":
        results = [bench(bpy, build(bpy, j["graph"]), j["param"], j["values"]) for j in _load(args[0])]
        with open(args[1], "w", encoding="utf-8") as fh:
            json.dump(results, fh)
    else:
        run_batch(_load(args[0]), args[1], lambda job: evaluate(bpy, build(bpy, job["graph"]), job["settings"]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
