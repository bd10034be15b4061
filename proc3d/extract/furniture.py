"""Assembled furniture part hierarchies in StructureNet's JSON format: test and benchmark data for
`pcgc extract`, with parts that touch each other (legs under a seat, a back on it, a lid on a
container) instead of random boxes, so contact detection, semantic parameters and symmetry can be
checked against shapes whose construction is known.

    generate("Chair", seed=7)             # a dict: json.dumps it and `pcgc extract` reads it
    generate("Table", seed=7, noise=0.0)  # exact contacts, exact symmetry, axis-aligned boxes
    contacts(data)                        # the pairs of leaves whose boxes touch (or overlap)

**Format.** Each node is `{"id", "label", "box", "children", "edges"}`; ids number the nodes in
pre-order. A leaf's box is the centre (3), the full edge lengths along dir1, dir2, dir3 (3), dir1
(3) and dir2 (3), with dir3 = normalize(cross(dir1, dir2)); an internal node's box is the
axis-aligned bounding box of its leaves. Edges on a parent index its children, in both directions
as in StructureNet: REF_SYM between mirrored siblings (all pairs of the four legs, the two arms,
two doors), TRANS_SYM between siblings in a row at equal steps (shelves, drawers, back slats), and
ADJ between every two siblings whose leaves touch, at every level (computed before the noise).

**Frame.** JSON is Y-up like StructureNet: the floor is y = 0 and up is +y; x is the width,
left to right. Every shape faces +z in JSON, as the real StructureNet chair in tests/data does
(its back is at -z): a chair's back, a bed's headboard and a cabinet's back panel are at -z, doors,
drawers and the seat's front edge at +z. After `hierarchy.load` ((x, y, z) -> (x, -z, y)) a shape
stands on z = 0 and faces -y: the chair back is at +y. Units are metres (real StructureNet shapes
are normalised and centred instead); the shape is assembled about the vertical through the origin,
then moved by a random horizontal offset of up to 0.1 m along x and z.

**Assembly** (every rule exact at noise = 0):
- Legs and feet stand on the floor (bottom face at y = 0) and their tops are the underside of what
  they carry (seat, tabletop, bed frame slab, cabinet body, container). There are four, at the
  corners, inset by one random amount: mirror images of each other across the carried part's two
  vertical centre planes. Stretchers run between the legs, touching their inner faces.
- Chair: the back stands on the seat's top face near its rear edge, then is tilted backwards by
  0-15 degrees (upright in about a third of the seeds) about its bottom rear edge, which stays on
  the seat; so a tilted back touches the seat along that edge. Arms (40 %), two mirror images,
  rest on the seat at its sides, from the back's front face forwards: one sofa-style block each,
  or a post on the seat carrying a horizontal bar.
- Table: the top (board, or glass) on the legs; optional aprons (tabletop_frame bars) under the
  top between the legs, and stretchers.
- Bed: the frame slab on four legs or on a surface base, the mattress on the slab, optional
  pillows on the mattress at the head end, a headboard on the floor against the slab's head end,
  an optional footboard (bed_side_surface_panel) against its foot end.
- StorageFurniture: a body of two side panels, a top, a bottom and a back panel, standing on feet,
  on a plinth (four base_side_panels) or on the floor; then open shelves inside, or doors
  (overlaid on the front face, with shelves inside), or a stack of drawers (fronts overlaid on the
  front, drawer boxes inside); handles on the fronts; an optional countertop on the body.
- TrashCan: the container box on the floor or on four feet, optionally on a wider container_bottom
  plate; an optional lid on the container's top.
No two leaves interpenetrate at noise = 0, and every leaf touches another (the contact graph of a
shape is connected).

**Ranges** (metres, uniform per seed): Chair seat width 0.38-0.6, depth 0.38-0.55, height (top)
0.4-0.5, thickness 0.03-0.08; legs 0.025-0.06 square, inset 0-0.05; back height 0.3-0.6,
thickness 0.02-0.06; arms 0.15-0.28 high. Table top 0.6-1.8 wide, 0.5-1.0 deep (at most its
width; square in some seeds), 0.7-0.78 high, 0.02-0.05 thick; legs 0.03-0.08, inset 0-0.1. Bed
0.9-1.9 wide, 1.9-2.2 long, frame top 0.25-0.45, mattress 0.15-0.3 thick, headboard 0.8-1.3 high.
StorageFurniture 0.4-1.6 wide, 0.3-0.6 deep, body 0.5-1.8 high, panels 0.012-0.025 thick, feet
0.04-0.15 high. TrashCan 0.2-0.45 wide and deep, 0.3-0.8 high, feet 0.01-0.05 high.

**Labels** (paths in proc3d/extract/part_semantics/<Category>.txt; every leaf is a
`leaf` entry there):
- Chair: chair/chair_seat/seat_surface/seat_single_surface;
  chair/chair_back/back_surface/back_single_surface, or chair/chair_back/back_frame/
  {back_frame_vertical_bar, back_frame_horizontal_bar} with chair/chair_back/back_surface/
  {back_single_surface | back_surface_vertical_bar}; chair/chair_base/regular_leg_base/
  {leg, bar_stretcher}; chair/chair_arm/{arm_sofa_style | arm_horizontal_bar, arm_near_vertical_bar}.
- Table: table/regular_table/tabletop/tabletop_surface/{board | glass},
  table/regular_table/tabletop/tabletop_frame/bar, table/regular_table/table_base/
  regular_leg_base/{leg, bar_stretcher}.
- Bed: bed/bed_unit/bed_sleep_area/{mattress, pillow}; bed/bed_unit/bed_frame/
  bed_frame_horizontal_surface/frame_horizontal_hard_surface, bed/bed_unit/bed_frame/
  bed_frame_base/regular_leg_base/{leg, bar_stretcher} or bed/bed_unit/bed_frame/bed_frame_base/
  surface_base, bed/bed_unit/bed_frame/headboard, bed/bed_unit/bed_frame/bed_side_surface/
  bed_side_surface_panel.
- StorageFurniture: storage_furniture/cabinet/cabinet_frame/{vertical_side_panel, top_panel,
  bottom_panel, back_panel}, storage_furniture/cabinet/{shelf, countertop},
  storage_furniture/cabinet/drawer/drawer_box/{drawer_front, drawer_side, drawer_back,
  drawer_bottom}, storage_furniture/cabinet/drawer/handle, storage_furniture/cabinet/cabinet_door/
  {cabinet_door_surface, handle}, storage_furniture/cabinet/cabinet_base/foot_base/foot or
  storage_furniture/cabinet/cabinet_base/panel_base/base_side_panel.
- TrashCan: trash_can/container/{container_box, container_bottom}, trash_can/cover/cover_lid,
  trash_can/base/foot.

**Noise.** After assembly every leaf box is perturbed independently: its centre by N(0, noise·L)
per coordinate, L the largest extent of the shape's bounding box; its orientation by a turn of
uniform(0, noise·300) degrees about a uniformly random axis (up to 0.9 degrees at the default
0.003); each edge length by a factor 1 + N(0, noise). The normal draws are clipped at 3 sigma, so
a contact is never off by more than a bounded amount (3·noise·L plus what the turn moves a corner).
The noise has its own random stream: for one seed the noisy shape is the exact one perturbed, with
the same parts. noise = 0 gives exact contacts, exact symmetry and axis-aligned boxes (except a
tilted chair back). The same category, seed and noise always give the same dict.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from proc3d.extract import boxes
from proc3d.extract.check import box_separation

F64 = np.ndarray[Any, np.dtype[np.float64]]
Vec = tuple[float, float, float]

CATEGORIES = ("Chair", "Table", "Bed", "StorageFurniture", "TrashCan")
OFFSET = 0.1  # the largest horizontal offset of a shape, metres
TOUCH = 1e-9  # boxes this close (or overlapping) are adjacent, for the ADJ edges
CLIP = 3.0  # the noise's normal draws are clipped at this many sigma

_SIGNS = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])


# ── boxes and nodes ──────────────────────────────────────────────────────────────────────────


@dataclass
class _Box:
    center: F64
    size: F64  # full edge lengths along the columns of rot
    rot: F64  # columns: dir1, dir2, dir3

    def edges(self) -> F64:
        out: F64 = self.rot * self.size
        return out

    def corners(self) -> F64:
        out: F64 = self.center + (_SIGNS * self.size) @ self.rot.T
        return out

    def turned(self, m: F64, pivot: F64) -> _Box:
        return _Box(pivot + m @ (self.center - pivot), self.size.copy(), m @ self.rot)

    def mirrored(self, axis: int) -> _Box:
        """The mirror image across the plane through the origin normal to `axis`."""
        m = np.eye(3)
        m[axis, axis] = -1.0
        return _Box(m @ self.center, self.size.copy(), m @ self.rot @ m)

    def structurenet(self) -> list[float]:
        return [float(v) for v in (*self.center, *self.size, *self.rot[:, 0], *self.rot[:, 1])]


def _from_structurenet(b: Sequence[float]) -> _Box:
    box = boxes.from_structurenet([float(x) for x in b])
    size = np.array(b[3:6], dtype=np.float64)
    return _Box(box.center, size, box.axes / np.where(size > 0, size, 1.0))


@dataclass
class _Node:
    label: str
    children: list[_Node] = field(default_factory=list)
    box: _Box | None = None  # leaves only
    symmetry: list[tuple[str, list[int]]] = field(default_factory=list)  # (edge type, child indices)
    adjacent: list[tuple[int, int]] = field(default_factory=list)

    def leaf_nodes(self) -> list[_Node]:
        if not self.children:
            return [self]
        return [leaf for c in self.children for leaf in c.leaf_nodes()]

    def boxes(self) -> list[_Box]:
        return [leaf.box for leaf in self.leaf_nodes() if leaf.box is not None]

    def apply(self, f: Callable[[_Box], _Box]) -> _Node:
        """Replaces every leaf box by f(box), in place; returns the node."""
        for leaf in self.leaf_nodes():
            if leaf.box is not None:
                leaf.box = f(leaf.box)
        return self

    def copy(self) -> _Node:
        box = None if self.box is None else _Box(self.box.center.copy(), self.box.size.copy(), self.box.rot.copy())
        return _Node(
            self.label,
            [c.copy() for c in self.children],
            box,
            [(t, list(i)) for t, i in self.symmetry],
            list(self.adjacent),
        )


def _leaf(label: str, lo: Vec, hi: Vec) -> _Node:
    """An axis-aligned leaf from its lowest and highest corners (x, y, z)."""
    a, b = np.array(lo, dtype=np.float64), np.array(hi, dtype=np.float64)
    if not np.all(b > a):
        raise AssertionError(f"{label}: an empty box {lo} .. {hi}")
    return _Node(label, box=_Box((a + b) / 2, b - a, np.eye(3)))


def _part(label: str, children: list[_Node], *symmetry: tuple[str, list[int]]) -> _Node:
    return _Node(label, children, symmetry=list(symmetry))


def _mirror(node: _Node, axis: int) -> _Node:
    """A copy mirrored across the vertical plane through the origin normal to x (0) or z (2)."""
    return node.copy().apply(lambda b: b.mirrored(axis))


def _corners(node: _Node) -> list[_Node]:
    """A node at the (+x, +z) corner and its three mirror images: four legs."""
    return [node, _mirror(node, 0), _mirror(node, 2), _mirror(_mirror(node, 0), 2)]


def _rot_x(angle: float) -> F64:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _axis_angle(axis: F64, angle: float) -> F64:
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    out: F64 = np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)
    return out


class _Draw:
    """The seed's random choices, by name."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def u(self, lo: float, hi: float) -> float:
        return float(self.rng.uniform(lo, hi))

    def chance(self, p: float) -> bool:
        return bool(self.rng.random() < p)

    def integer(self, lo: int, hi: int) -> int:
        """lo..hi inclusive."""
        return int(self.rng.integers(lo, hi + 1))


# ── the categories ───────────────────────────────────────────────────────────────────────────


def _leg_base(r: _Draw, x: float, z: float, s: float, top: float, stretchers: float) -> _Node:
    """regular_leg_base: four s × s legs centred at (±x, ±z) from the floor to `top`, and with
    probability `stretchers` a pair of side stretchers between front and back legs (and, half the
    time, a front and back pair), each touching the inner faces of two legs."""
    legs = _corners(_leaf("leg", (x - s / 2, 0.0, z - s / 2), (x + s / 2, top, z + s / 2)))
    kids, sym = list(legs), [("REF_SYM", [0, 1, 2, 3])]
    if r.chance(stretchers):
        st = r.u(0.4, 0.7) * s
        y = r.u(0.2, 0.5) * top
        side = _leaf("bar_stretcher", (x - st / 2, y - st / 2, -z + s / 2), (x + st / 2, y + st / 2, z - s / 2))
        kids += [side, _mirror(side, 0)]
        sym.append(("REF_SYM", [4, 5]))
        if r.chance(0.5):
            y = r.u(0.2, 0.5) * top
            front = _leaf("bar_stretcher", (-x + s / 2, y - st / 2, z - st / 2), (x - s / 2, y + st / 2, z + st / 2))
            kids += [front, _mirror(front, 2)]
            sym.append(("REF_SYM", [6, 7]))
    return _part("regular_leg_base", kids, *sym)


def _chair(r: _Draw) -> _Node:
    w, d, h, t = r.u(0.38, 0.6), r.u(0.38, 0.55), r.u(0.4, 0.5), r.u(0.03, 0.08)
    seat = _part(
        "chair_seat",
        [_part("seat_surface", [_leaf("seat_single_surface", (-w / 2, h - t, -d / 2), (w / 2, h, d / 2))])],
    )
    s, inset = r.u(0.025, 0.06), r.u(0.0, 0.05)
    base = _part("chair_base", [_leg_base(r, w / 2 - inset - s / 2, d / 2 - inset - s / 2, s, h - t, 0.4)])
    back, back_front = _chair_back(r, w, d, h)
    children = [back, seat, base]
    if r.chance(0.4):
        children += _chair_arms(r, w, d, h, back_front)
        return _part("chair", children, ("REF_SYM", [3, 4]))
    return _part("chair", children)


def _chair_back(r: _Draw, w: float, d: float, h: float) -> tuple[_Node, float]:
    """The back on the seat's top face (y = h), its rear face near the seat's rear edge, tilted
    backwards about its bottom rear edge; and the z of its front face before the tilt."""
    tb, hb = r.u(0.02, 0.06), r.u(0.3, 0.6)
    half = w / 2 - r.u(0.0, 0.03)
    z0 = -d / 2 + r.u(0.0, 0.02)
    z1, top = z0 + tb, h + hb
    if r.chance(0.5):
        surface = _part("back_surface", [_leaf("back_single_surface", (-half, h, z0), (half, top, z1))])
        back = _part("chair_back", [surface])
    else:
        bw, bh = r.u(0.02, 0.05), r.u(0.03, 0.08)
        bar = _leaf("back_frame_vertical_bar", (half - bw, h, z0), (half, top, z1))
        rail = _leaf("back_frame_horizontal_bar", (-half + bw, top - bh, z0), (half - bw, top, z1))
        frame = _part("back_frame", [bar, _mirror(bar, 0), rail], ("REF_SYM", [0, 1]))
        ts = r.u(0.4, 1.0) * tb
        zs0, inner = z0 + (tb - ts) / 2, half - bw
        if r.chance(0.5):
            surface = _part(
                "back_surface", [_leaf("back_single_surface", (-inner, h, zs0), (inner, top - bh, zs0 + ts))]
            )
        else:
            k = r.integer(2, 5)
            step = 2 * inner / (k + 1)
            sw = r.u(0.3, 0.6) * step
            slats = [
                _leaf("back_surface_vertical_bar", (c - sw / 2, h, zs0), (c + sw / 2, top - bh, zs0 + ts))
                for c in (-inner + (j + 1) * step for j in range(k))
            ]
            surface = _part("back_surface", slats, ("TRANS_SYM", list(range(k))))
        back = _part("chair_back", [frame, surface])
    if r.chance(0.7):
        # Rx(-tilt) takes up (+y) to (0, cos, -sin): the top goes back (-z).
        m, pivot = _rot_x(-math.radians(r.u(0.0, 15.0))), np.array([0.0, h, z0])
        back.apply(lambda b: b.turned(m, pivot))
    return back, z1


def _chair_arms(r: _Draw, w: float, d: float, h: float, back_front: float) -> list[_Node]:
    """Two arms on the seat's top at its sides, from the back's front face forwards."""
    ah, front = r.u(0.15, 0.28), d / 2 - r.u(0.0, 0.05)
    if r.chance(0.4):
        aw = r.u(0.03, 0.08)
        arm = _part("chair_arm", [_leaf("arm_sofa_style", (w / 2 - aw, h, back_front), (w / 2, h + ah, front))])
    else:
        ps, bt = r.u(0.02, 0.04), r.u(0.02, 0.04)
        aw, xc = r.u(ps, 0.07), w / 2 - ps / 2
        post = _leaf("arm_near_vertical_bar", (w / 2 - ps, h, front - ps), (w / 2, h + ah - bt, front))
        bar = _leaf(
            "arm_horizontal_bar", (xc - aw / 2, h + ah - bt, back_front), (xc + aw / 2, h + ah, front + r.u(0.0, 0.03))
        )
        arm = _part("chair_arm", [bar, post])
    return [arm, _mirror(arm, 0)]


def _table(r: _Draw) -> _Node:
    w = r.u(0.6, 1.8)
    d = w if w <= 1.0 and r.chance(0.25) else r.u(0.5, min(1.0, w))
    h, t = r.u(0.7, 0.78), r.u(0.02, 0.05)
    surface = _leaf("glass" if r.chance(0.15) else "board", (-w / 2, h - t, -d / 2), (w / 2, h, d / 2))
    top_parts = [_part("tabletop_surface", [surface])]
    s, inset = r.u(0.03, 0.08), r.u(0.0, 0.1)
    x, z = w / 2 - inset - s / 2, d / 2 - inset - s / 2
    legs = _leg_base(r, x, z, s, h - t, 0.35)
    if r.chance(0.5):  # aprons: under the top, between the legs, centred on the legs' axes
        ah, at = r.u(0.06, 0.12), r.u(0.4, 0.8) * s
        y0, y1 = h - t - ah, h - t
        front = _leaf("bar", (-x + s / 2, y0, z - at / 2), (x - s / 2, y1, z + at / 2))
        side = _leaf("bar", (x - at / 2, y0, -z + s / 2), (x + at / 2, y1, z - s / 2))
        aprons = [front, _mirror(front, 2), side, _mirror(side, 0)]
        top_parts.append(_part("tabletop_frame", aprons, ("REF_SYM", [0, 1]), ("REF_SYM", [2, 3])))
    regular = _part("regular_table", [_part("tabletop", top_parts), _part("table_base", [legs])])
    return _part("table", [regular])


def _bed(r: _Draw) -> _Node:
    w, length = r.u(0.9, 1.9), r.u(1.9, 2.2)
    fh, ft = r.u(0.25, 0.45), r.u(0.03, 0.06)
    slab = _leaf("frame_horizontal_hard_surface", (-w / 2, fh - ft, -length / 2), (w / 2, fh, length / 2))
    frame = [_part("bed_frame_horizontal_surface", [slab])]
    if r.chance(0.65):
        s, inset = r.u(0.04, 0.1), r.u(0.0, 0.15)
        legs = _leg_base(r, w / 2 - inset - s / 2, length / 2 - inset - s / 2, s, fh - ft, 0.3)
        frame.append(_part("bed_frame_base", [legs]))
    else:
        i = r.u(0.0, 0.1)
        block = _leaf("surface_base", (-w / 2 + i, 0.0, -length / 2 + i), (w / 2 - i, fh - ft, length / 2 - i))
        frame.append(_part("bed_frame_base", [block]))
    hbt = r.u(0.03, 0.08)
    frame.append(_leaf("headboard", (-w / 2, 0.0, -length / 2 - hbt), (w / 2, r.u(0.8, 1.3), -length / 2)))
    if r.chance(0.4):
        fbt, fbh = r.u(0.03, 0.06), fh + r.u(0.0, 0.35)
        foot = _leaf("bed_side_surface_panel", (-w / 2, 0.0, length / 2), (w / 2, fbh, length / 2 + fbt))
        frame.append(_part("bed_side_surface", [foot]))
    mi, mt = r.u(0.0, 0.03), r.u(0.15, 0.3)
    top = fh + mt
    sleep = [_leaf("mattress", (-w / 2 + mi, fh, -length / 2), (w / 2 - mi, top, length / 2 - mi))]
    sym: list[tuple[str, list[int]]] = []
    if r.chance(0.6):
        pt, pd, z0 = r.u(0.08, 0.15), r.u(0.3, 0.45), -length / 2 + r.u(0.0, 0.08)
        if w > 1.3:  # two, one on each half
            pw, c = r.u(0.45, 0.6), (w / 2 - mi) / 2
            pillow = _leaf("pillow", (c - pw / 2, top, z0), (c + pw / 2, top + pt, z0 + pd))
            sleep += [pillow, _mirror(pillow, 0)]
            sym.append(("REF_SYM", [1, 2]))
        else:
            pw = r.u(0.45, 0.7)
            sleep.append(_leaf("pillow", (-pw / 2, top, z0), (pw / 2, top + pt, z0 + pd)))
    unit = _part("bed_unit", [_part("bed_sleep_area", sleep, *sym), _part("bed_frame", frame)])
    return _part("bed", [unit])


def _storage(r: _Draw) -> _Node:
    w, d, hb, p = r.u(0.4, 1.6), r.u(0.3, 0.6), r.u(0.5, 1.8), r.u(0.012, 0.025)
    base: _Node | None = None
    y0 = 0.0
    kind = r.u(0.0, 1.0)
    if kind < 0.4:  # feet at the corners
        y0, s, i = r.u(0.04, 0.15), r.u(0.03, 0.06), r.u(0.0, 0.04)
        x, z = w / 2 - i - s / 2, d / 2 - i - s / 2
        feet = _corners(_leaf("foot", (x - s / 2, 0.0, z - s / 2), (x + s / 2, y0, z + s / 2)))
        base = _part("cabinet_base", [_part("foot_base", feet, ("REF_SYM", [0, 1, 2, 3]))])
    elif kind < 0.8:  # a plinth of four panels, set back by i
        y0, i = r.u(0.05, 0.12), r.u(0.0, 0.04)
        side = _leaf("base_side_panel", (w / 2 - i - p, 0.0, -d / 2 + i), (w / 2 - i, y0, d / 2 - i))
        front = _leaf("base_side_panel", (-w / 2 + i + p, 0.0, d / 2 - i - p), (w / 2 - i - p, y0, d / 2 - i))
        panels = [side, _mirror(side, 0), front, _mirror(front, 2)]
        base = _part("cabinet_base", [_part("panel_base", panels, ("REF_SYM", [0, 1]), ("REF_SYM", [2, 3]))])
    y1 = y0 + hb
    side = _leaf("vertical_side_panel", (w / 2 - p, y0, -d / 2), (w / 2, y1, d / 2))
    body = [
        side,
        _mirror(side, 0),
        _leaf("top_panel", (-w / 2 + p, y1 - p, -d / 2), (w / 2 - p, y1, d / 2)),
        _leaf("bottom_panel", (-w / 2 + p, y0, -d / 2), (w / 2 - p, y0 + p, d / 2)),
        _leaf("back_panel", (-w / 2 + p, y0 + p, -d / 2), (w / 2 - p, y1 - p, -d / 2 + p)),
    ]
    kids: list[_Node] = [_part("cabinet_frame", body, ("REF_SYM", [0, 1]))]
    sym: list[tuple[str, list[int]]] = []
    front_depth = 0.0

    def shelves(k: int) -> None:
        si = r.u(0.0, 0.03)
        first = len(kids)
        for j in range(1, k + 1):
            c = y0 + p + (hb - 2 * p) * j / (k + 1)
            kids.append(_leaf("shelf", (-w / 2 + p, c - p / 2, -d / 2 + p), (w / 2 - p, c + p / 2, d / 2 - si)))
        if k > 1:
            sym.append(("TRANS_SYM", list(range(first, len(kids)))))

    layout = r.u(0.0, 1.0)
    if layout < 0.3:
        shelves(r.integer(1, 4))
    elif layout < 0.65:
        front_depth = dt = r.u(0.015, 0.025)
        two = w > 0.6 and r.chance(0.8)
        hw, hh, hd = r.u(0.01, 0.02), r.u(0.08, 0.2), r.u(0.015, 0.03)
        hy = y0 + hb * r.u(0.45, 0.75)
        with_handle = r.chance(0.75)
        lo_x = 0.0 if two else -w / 2
        hx = r.u(0.03, 0.08) if two else w / 2 - r.u(0.03, 0.08)
        door = [_leaf("cabinet_door_surface", (lo_x, y0, d / 2), (w / 2, y1, d / 2 + dt))]
        if with_handle:
            door.append(
                _leaf("handle", (hx - hw / 2, hy - hh / 2, d / 2 + dt), (hx + hw / 2, hy + hh / 2, d / 2 + dt + hd))
            )
        shelves(r.integer(0, 3))
        first = len(kids)
        kids.append(_part("cabinet_door", door))
        if two:
            kids.append(_mirror(kids[-1], 0))
            sym.append(("REF_SYM", [first, first + 1]))
    else:
        front_depth = dt = r.u(0.015, 0.025)
        n = r.integer(2, min(5, int(hb / 0.12)))
        step = hb / n
        hw, hh, hd = r.u(0.08, min(0.2, 0.4 * w)), r.u(0.015, 0.03), r.u(0.015, 0.03)
        with_handle, with_box = r.chance(0.8), r.chance(0.5)
        q, g, gb, fill = r.u(0.008, 0.015), r.u(0.0, 0.012), r.u(0.0, 0.03), r.u(0.6, 0.9)
        first = len(kids)
        for j in range(n):
            lo, hi = y0 + j * step, y0 + (j + 1) * step
            box = [_leaf("drawer_front", (-w / 2, lo, d / 2), (w / 2, hi, d / 2 + dt))]
            box_sym: list[tuple[str, list[int]]] = []
            if with_box:  # inside the body: sides, back and bottom behind the front
                b0 = lo + p
                b1 = b0 + (step - 2 * p) * fill
                xi, zb = w / 2 - p - g, -d / 2 + p + gb
                side_ = _leaf("drawer_side", (xi - q, b0, zb), (xi, b1, d / 2))
                box += [
                    side_,
                    _mirror(side_, 0),
                    _leaf("drawer_back", (-xi + q, b0, zb), (xi - q, b1, zb + q)),
                    _leaf("drawer_bottom", (-xi + q, b0, zb + q), (xi - q, b0 + q, d / 2)),
                ]
                box_sym.append(("REF_SYM", [1, 2]))
            drawer = [_part("drawer_box", box, *box_sym)]
            if with_handle:
                c = (lo + hi) / 2
                drawer.append(_leaf("handle", (-hw / 2, c - hh / 2, d / 2 + dt), (hw / 2, c + hh / 2, d / 2 + dt + hd)))
            kids.append(_part("drawer", drawer))
        sym.append(("TRANS_SYM", list(range(first, len(kids)))))
    if r.chance(0.3):
        ct, side_over, front_over = r.u(0.02, 0.04), r.u(0.0, 0.02), r.u(0.0, 0.03)
        kids.insert(
            0,
            _leaf(
                "countertop",
                (-w / 2 - side_over, y1, -d / 2),
                (w / 2 + side_over, y1 + ct, d / 2 + front_depth + front_over),
            ),
        )
        sym = [(t, [i + 1 for i in idx]) for t, idx in sym]
    if base is not None:
        kids.append(base)
    return _part("storage_furniture", [_part("cabinet", kids, *sym)])


def _trash_can(r: _Draw) -> _Node:
    w = r.u(0.2, 0.45)
    d = w if r.chance(0.5) else r.u(0.2, 0.45)
    h = r.u(0.3, 0.8)
    base: _Node | None = None
    y0 = 0.0
    if r.chance(0.4):
        y0, s, i = r.u(0.01, 0.05), r.u(0.02, 0.05), r.u(0.0, 0.03)
        x, z = w / 2 - i - s / 2, d / 2 - i - s / 2
        feet = _corners(_leaf("foot", (x - s / 2, 0.0, z - s / 2), (x + s / 2, y0, z + s / 2)))
        base = _part("base", feet, ("REF_SYM", [0, 1, 2, 3]))
    y1 = y0
    bottom: list[_Node] = []
    if r.chance(0.35):
        cb, co = r.u(0.01, 0.03), r.u(0.0, 0.01)
        y1 = y0 + cb
        bottom.append(_leaf("container_bottom", (-w / 2 - co, y0, -d / 2 - co), (w / 2 + co, y1, d / 2 + co)))
    top = y0 + h
    kids = [_part("container", [_leaf("container_box", (-w / 2, y1, -d / 2), (w / 2, top, d / 2)), *bottom])]
    if r.chance(0.7):
        lt, lo = r.u(0.01, 0.05), r.u(0.0, 0.015)
        kids.append(
            _part("cover", [_leaf("cover_lid", (-w / 2 - lo, top, -d / 2 - lo), (w / 2 + lo, top + lt, d / 2 + lo))])
        )
    if base is not None:
        kids.append(base)
    return _part("trash_can", kids)


_BUILDERS: dict[str, Callable[[_Draw], _Node]] = {
    "Chair": _chair,
    "Table": _table,
    "Bed": _bed,
    "StorageFurniture": _storage,
    "TrashCan": _trash_can,
}


# ── contact, noise, JSON ─────────────────────────────────────────────────────────────────────


def _unit(v: F64) -> F64 | None:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-9 else None


def _separation(a: _Box, b: _Box, stop: float = math.inf) -> float:
    return box_separation(a.center, a.edges(), b.center, b.edges(), stop)


def separation(a: Sequence[float], b: Sequence[float]) -> float:
    """The separating-axis gap between two StructureNet boxes (12 floats each): > 0 apart (a lower
    bound on their distance), 0 touching, < 0 overlapping."""
    return _separation(_from_structurenet(a), _from_structurenet(b))


def leaves(data: Mapping[str, Any]) -> list[tuple[str, list[float]]]:
    """Every leaf's path and box, in pre-order. A path joins the labels from the root with '/';
    a label that repeats among siblings gets '#k', its k-th occurrence (leg#0 ... leg#3)."""
    out: list[tuple[str, list[float]]] = []

    def walk(node: Mapping[str, Any], path: str) -> None:
        children = node.get("children") or []
        if not children:
            out.append((path, [float(x) for x in node["box"]]))
            return
        labels = [str(c["label"]) for c in children]
        seen: dict[str, int] = {}
        for c, label in zip(children, labels, strict=True):
            k = seen.get(label, 0)
            seen[label] = k + 1
            walk(c, f"{path}/{label}#{k}" if labels.count(label) > 1 else f"{path}/{label}")

    walk(data, str(data["label"]))
    return out


def contacts(data: Mapping[str, Any], tol: float = 1e-6) -> list[tuple[str, str]]:
    """The pairs of leaves (paths as `leaves` names them, in pre-order) whose boxes touch or
    overlap: separating-axis gap at most `tol`."""
    found = [(path, _from_structurenet(b)) for path, b in leaves(data)]
    return [(pa, pb) for i, (pa, a) in enumerate(found) for pb, b in found[i + 1 :] if _separation(a, b, tol) <= tol]


def _adjacency(node: _Node) -> None:
    """ADJ pairs between every two children whose leaves touch, at every level."""
    boxes = [c.boxes() for c in node.children]
    node.adjacent = [
        (i, j)
        for i in range(len(boxes))
        for j in range(i + 1, len(boxes))
        if any(_separation(a, b, TOUCH) <= TOUCH for a in boxes[i] for b in boxes[j])
    ]
    for c in node.children:
        _adjacency(c)


def _clipped(rng: np.random.Generator, n: int) -> F64:
    out: F64 = np.clip(rng.normal(size=n), -CLIP, CLIP)
    return out


def _perturb(root: _Node, noise: float, rng: np.random.Generator) -> None:
    corners = np.concatenate([b.corners() for b in root.boxes()])
    scale = float((corners.max(axis=0) - corners.min(axis=0)).max())
    turn = math.radians(noise * 300.0)

    def jitter(b: _Box) -> _Box:
        center = b.center + _clipped(rng, 3) * noise * scale
        axis = _unit(rng.normal(size=3))
        m = np.eye(3) if axis is None else _axis_angle(axis, float(rng.uniform(0.0, turn)))
        size = b.size * (1.0 + _clipped(rng, 3) * noise)
        return _Box(center, size, m @ b.rot)

    root.apply(jitter)


def _json(node: _Node, counter: list[int]) -> dict[str, object]:
    out: dict[str, object] = {"id": counter[0], "label": node.label}
    counter[0] += 1
    if node.box is not None and not node.children:
        out["box"] = node.box.structurenet()
        return out
    corners = np.concatenate([b.corners() for b in node.boxes()])
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    out["box"] = [float(v) for v in (*((lo + hi) / 2), *(hi - lo), 1.0, 0.0, 0.0, 0.0, 1.0, 0.0)]
    out["children"] = [_json(c, counter) for c in node.children]
    edges: list[dict[str, object]] = []
    for kind, idx in node.symmetry:
        edges += [{"part_a": a, "part_b": b, "type": kind, "params": []} for a in idx for b in idx if a != b]
    for a, b in node.adjacent:
        edges += [
            {"part_a": a, "part_b": b, "type": "ADJ", "params": []},
            {"part_a": b, "part_b": a, "type": "ADJ", "params": []},
        ]
    out["edges"] = edges
    return out


def generate(category: str, seed: int, noise: float = 0.003) -> dict[str, object]:
    """An assembled `category` shape (one of CATEGORIES) as a StructureNet hierarchy dict, the same
    for the same arguments (`seed` a non-negative int); `noise` perturbs every leaf box after
    assembly (module docstring)."""
    if category not in _BUILDERS:
        raise ValueError(f"unknown category {category!r}: one of {', '.join(CATEGORIES)}")
    if not noise >= 0.0:
        raise ValueError(f"noise must be >= 0, got {noise}")
    k = CATEGORIES.index(category)
    draw = _Draw(np.random.default_rng([seed, k]))
    root = _BUILDERS[category](draw)
    offset = np.array([draw.u(-OFFSET, OFFSET), 0.0, draw.u(-OFFSET, OFFSET)])
    root.apply(lambda b: _Box(b.center + offset, b.size, b.rot))
    _adjacency(root)
    if noise > 0.0:
        _perturb(root, noise, np.random.default_rng([seed, k, 1]))
    return _json(root, [0])
