"""Targets `gltf` and `glb`: the evaluated mesh as glTF 2.0, baked at the given parameters.

- Y-up, as glTF requires: PCG's (x, y, z) is written as (x, z, -y).
- One node per named part (faces whose part has no name go to a node named after the program),
  all children of a root node named after the program.
- The root node's `extras.pcg` carries every parameter with its range and the value it was baked
  at, so a viewer can show what the file was made from.
`pcgc FILE --target gltf -o out.glb` writes the binary form (the file extension decides).
pygltflib builds the document; buffers are embedded (a data URI in .gltf, the BIN chunk in .glb).
"""

from __future__ import annotations

import base64
from typing import Any

import numpy as np

from proc3d import __version__
from proc3d.backends import Target
from proc3d.backends.support import evaluated
from proc3d.geometry.data import I64, Mesh, triangulate
from proc3d.geometry.evaluate import evaluate
from proc3d.ir.core import Program
from proc3d.optional import require

_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def _parts(mesh: Mesh, fallback: str) -> list[tuple[str, I64]]:
    """(part name, triangles) per part, in order of first appearance."""
    tris = triangulate(mesh)
    sizes = np.maximum(mesh.face_sizes - 2, 0)
    tri_part = np.repeat(mesh.face_part, sizes)
    names = [*mesh.parts]
    out = []
    for index in dict.fromkeys(tri_part.tolist()):
        name = names[index] if index >= 0 else fallback
        out.append((name, tris[tri_part == index]))
    return out


def document(program: Program, target: str) -> Any:
    g = require("pygltflib", f"the {target} target", source=program.source)  # a target's library, only here

    mesh = evaluate(program)
    blob = bytearray()
    views, accessors, meshes, nodes = [], [], [], []

    def add_view(data: bytes, target: int) -> int:
        while len(blob) % 4:
            blob.append(0)
        views.append(g.BufferView(buffer=0, byteOffset=len(blob), byteLength=len(data), target=target))
        blob.extend(data)
        return len(views) - 1

    for name, tris in _parts(mesh, program.name):
        used, local = np.unique(tris, return_inverse=True)
        positions = (mesh.vertices[used] @ _Y_UP.T).astype(np.float32)
        indices = local.reshape(-1).astype(np.uint32)
        pv = add_view(positions.tobytes(), g.ARRAY_BUFFER)
        accessors.append(
            g.Accessor(
                bufferView=pv,
                componentType=g.FLOAT,
                count=len(positions),
                type=g.VEC3,
                min=positions.min(axis=0).tolist(),
                max=positions.max(axis=0).tolist(),
            )
        )
        iv = add_view(indices.tobytes(), g.ELEMENT_ARRAY_BUFFER)
        accessors.append(g.Accessor(bufferView=iv, componentType=g.UNSIGNED_INT, count=len(indices), type=g.SCALAR))
        prim = g.Primitive(attributes=g.Attributes(POSITION=len(accessors) - 2), indices=len(accessors) - 1)
        meshes.append(g.Mesh(name=name, primitives=[prim]))
        nodes.append(g.Node(name=name, mesh=len(meshes) - 1))
    params = [p.to_dict() | {"value": list(v) if isinstance(v, tuple) else v} for p, v in program.baked]
    root = g.Node(
        name=program.name,
        children=list(range(1, len(nodes) + 1)),
        extras={"pcg": {"program": program.name, "params": params}},
    )
    gltf = g.GLTF2(
        asset=g.Asset(version="2.0", generator=f"pcgc {__version__}"),
        scene=0,
        scenes=[g.Scene(name=program.name, nodes=[0])],
        nodes=[root, *nodes],
        meshes=meshes,
        accessors=accessors,
        bufferViews=views,
        buffers=[g.Buffer(byteLength=len(blob))] if blob else [],
    )
    if not blob:
        gltf.bufferViews, gltf.accessors = [], []
    return gltf, bytes(blob)


def emit_gltf(program: Program) -> str:
    gltf, blob = document(program, "gltf")
    if blob:
        gltf.buffers[0].uri = "data:application/octet-stream;base64," + base64.b64encode(blob).decode("ascii")
    return str(gltf.to_json(separators=(",", ":"))) + "\n"


def emit_glb(program: Program) -> bytes:
    gltf, blob = document(program, "glb")
    if not blob:
        return _glb_without_buffer(gltf)
    gltf.set_binary_blob(blob)
    data: bytes = b"".join(gltf.save_to_bytes())
    return data


def _glb_without_buffer(gltf: Any) -> bytes:
    """A GLB of only its JSON chunk. pygltflib's writer always adds a buffer, of length 0 when there
    is no geometry, which the validator rejects (VALUE_NOT_IN_RANGE): written here by the spec."""
    import struct

    text = str(gltf.to_json(separators=(",", ":"))).encode("utf-8")
    text += b" " * (-len(text) % 4)  # chunks are 4-byte aligned, JSON padded with spaces
    header = struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(text))
    return header + struct.pack("<I4s", len(text), b"JSON") + text


GLTF = Target(
    "gltf",
    "glTF 2.0 JSON (Y-up, a node per part, parameters in extras); -o x.glb writes binary",
    ".gltf",
    True,
    frozenset(),
    emit_gltf,
    retarget={".glb": "glb"},  # the extension picks glTF's binary form
    supports=evaluated,
)
GLB = Target("glb", "binary glTF 2.0 (as gltf)", ".glb", True, frozenset(), emit_glb, supports=evaluated)
