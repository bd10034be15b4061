"""The geometry frame (docs/editor.md): a mesh and its curves as flat little-endian arrays, grouped by part.

A slider move mostly moves vertices: `Frames` remembers the bytes it last sent for each array and
sends only those that changed, so the page updates one buffer in place.
"""

from __future__ import annotations

import json
import struct
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from proc3d.geometry.data import Curves, Mesh, triangulate

Array = NDArray[Any]

MAGIC = b"PCGF"
_DTYPES = {"f32": "<f4", "u32": "<u4"}


def mesh_arrays(mesh: Mesh, curves: Curves) -> tuple[dict[str, Array], list[dict[str, object]]]:
    """The frame's arrays and groups: triangles and curve segments, each sorted by part."""
    arrays, groups = mesh_topology(mesh)
    curve_arrays, curve_groups = curve_arrays_of(curves)
    return {"positions": positions(mesh), **arrays, **curve_arrays}, groups + curve_groups


def positions(mesh: Mesh) -> Array:
    return mesh.vertices.astype("<f4").reshape(-1)


def mesh_topology(mesh: Mesh) -> tuple[dict[str, Array], list[dict[str, object]]]:
    """Triangles sorted by part, the wireframe's edges, and the parts' runs of triangles."""
    tris = triangulate(mesh)
    tri_face = np.repeat(np.arange(len(mesh.face_sizes)), np.maximum(mesh.face_sizes - 2, 0))
    tri_part = mesh.face_part[tri_face] if len(tri_face) else np.zeros(0, np.int64)
    order = np.argsort(tri_part, kind="stable")
    arrays = {"triangles": tris[order].astype("<u4").reshape(-1), "edges": _edges(mesh).astype("<u4").reshape(-1)}
    return arrays, _runs(tri_part[order], [*mesh.parts], "mesh", 3)


def curve_arrays_of(curves: Curves) -> tuple[dict[str, Array], list[dict[str, object]]]:
    """Curve points and their segments (a closed spline's last one back to its start), sorted by part."""
    points, segments, seg_part, names = [], [], [], []
    base = 0
    for spline in curves.splines:
        n = len(spline.points)
        if n == 0:
            continue
        idx = np.arange(n - 1 + (spline.cyclic and n > 2))
        segments.append(np.stack([idx, (idx + 1) % n], axis=1) + base)
        if spline.part not in names:
            names.append(spline.part)
        seg_part.append(np.full(len(idx), names.index(spline.part)))
        points.append(spline.points)
        base += n
    seg = np.concatenate(segments) if segments else np.zeros((0, 2), np.int64)
    part = np.concatenate(seg_part) if seg_part else np.zeros(0, np.int64)
    order = np.argsort(part, kind="stable")
    arrays = {
        "curve_positions": (np.concatenate(points) if points else np.zeros((0, 3))).astype("<f4").reshape(-1),
        "curve_segments": seg[order].astype("<u4").reshape(-1),
    }
    return arrays, _runs(part[order], names, "curve", 2)


def _runs(part: Array, names: list[str], kind: str, width: int) -> list[dict[str, object]]:
    """One group per run of equal part indices, in index-array units (`width` indices an element)."""
    if not len(part):
        return []
    cuts = np.flatnonzero(np.diff(part)) + 1
    starts = np.concatenate([[0], cuts])
    ends = np.concatenate([cuts, [len(part)]])
    return [
        {"part": names[p] if p >= 0 else "", "kind": kind, "start": int(s) * width, "count": int(e - s) * width}
        for s, e, p in zip(starts.tolist(), ends.tolist(), part[starts].tolist(), strict=True)
    ]


def _edges(mesh: Mesh) -> Array:
    """Each polygon edge once (for the wireframe), and the loose edges."""
    sizes, corners = mesh.face_sizes, mesh.corners
    if len(corners):
        starts = np.repeat(np.cumsum(sizes) - sizes, sizes)
        at = np.arange(len(corners))
        nxt = np.where(at + 1 == starts + np.repeat(sizes, sizes), starts, at + 1)
        pairs = np.sort(np.stack([corners[at], corners[nxt]], axis=1), axis=1)
    else:
        pairs = np.zeros((0, 2), np.int64)
    loose = np.sort(mesh.edges.reshape(-1, 2), axis=1) if len(mesh.edges) else np.zeros((0, 2), np.int64)
    both = np.concatenate([pairs, loose])
    unique: Array = np.unique(both, axis=0) if len(both) else both
    return unique


def encode(header: dict[str, object], arrays: dict[str, Array]) -> bytes:
    """MAGIC, the header's length, the header (JSON, space-padded to 4 bytes), then the arrays."""
    blobs, layout, offset = [], {}, 0
    for name, array in arrays.items():
        data = array.tobytes()
        dtype = "f32" if array.dtype.kind == "f" else "u32"
        layout[name] = {"dtype": dtype, "offset": offset, "count": int(array.size)}
        blobs.append(data)
        offset += len(data)  # 4-byte elements: every offset stays a multiple of 4
    text = json.dumps({**header, "arrays": layout}, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    return MAGIC + struct.pack("<I", len(text)) + text + b"".join(blobs)


def decode(frame: bytes) -> tuple[dict[str, object], dict[str, Array]]:
    """The inverse of `encode` (for tests and benchmarks)."""
    if frame[:4] != MAGIC:
        raise ValueError("not a geometry frame")
    (length,) = struct.unpack("<I", frame[4:8])
    header = json.loads(frame[8 : 8 + length])
    data = frame[8 + length :]
    arrays = {}
    for name, spec in header["arrays"].items():
        dtype = _DTYPES[spec["dtype"]]
        arrays[name] = np.frombuffer(data, dtype, spec["count"], spec["offset"])
    return header, arrays


@dataclass
class Frames:
    """What one page holds: the bytes of each array last sent, and the groups.

    Live edits give back the same topology arrays (the evaluator reuses them), so the triangles
    and edges derived from a mesh are kept while its topology is the same objects."""

    sent: dict[str, bytes] = field(default_factory=dict)
    groups: list[dict[str, object]] | None = None
    _topology_of: tuple[object, ...] = ()
    _topology: tuple[dict[str, Array], list[dict[str, object]]] = ({}, [])

    def frame(self, id_: object, mesh: Mesh, curves: Curves, compute_ms: float, full: bool) -> bytes:
        t0 = time.perf_counter()
        if full:
            self.sent.clear()
            self.groups = None
        key = (mesh.face_sizes, mesh.corners, mesh.face_part, mesh.edges, mesh.parts)
        same = len(key) == len(self._topology_of) and all(a is b for a, b in zip(key, self._topology_of, strict=True))
        if not same:
            self._topology = mesh_topology(mesh)
            self._topology_of = key
        topo, mesh_groups = self._topology
        curve_arrays, curve_groups = curve_arrays_of(curves)
        arrays = {"positions": positions(mesh), **topo, **curve_arrays}
        groups = mesh_groups + curve_groups
        changed = {}
        for name, array in arrays.items():
            if same and not full and name in topo:
                continue  # the very arrays sent last time
            data = array.tobytes()
            if self.sent.get(name) != data:
                changed[name] = array
                self.sent[name] = data
        header: dict[str, object] = {
            "id": id_,
            "vertex_count": len(mesh.vertices),
            "triangle_count": int(topo["triangles"].size // 3),
            "curve_segment_count": int(curve_arrays["curve_segments"].size // 2),
            "compute_ms": round(compute_ms, 3),
        }
        if groups != self.groups:
            header["groups"] = groups
            self.groups = groups
        header["encode_ms"] = round((time.perf_counter() - t0) * 1000, 3)
        return encode(header, changed)
