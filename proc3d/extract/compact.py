"""Compact extraction (`pcgc extract --style compact`, the default): a part hierarchy becomes a
short program whose parameters are the shape's named dimensions, with attached parts following.

1. **Parts.** Siblings with one label merge (four `leg`s are one part); the levels between the root
   and the leaves are not parts, so single-child chains (chair_back / back_surface /
   back_single_surface) are one part, named by its most specific label, its full path in the
   header. A part a user would switch off (a chair's back and arms: categories.py) keeps a switch.
2. **Canonical boxes.** A box whose rotation is within SNAP_DEGREES of the axes is axis-aligned:
   `cube(size=(w, d, h)) |> T(x, y, z)`; any other keeps one `R`.
3. **Symmetry.** A part of two boxes mirrored across a vertical plane, or four at a rectangle's
   corners, within SYMMETRY of the shape's diagonal, is one box (their mean) with `mirror`, or with
   `instance` on a `rectangle`'s corners as in the paper's table.
4. **Semantic parameters and attachments.** For the five categories, the body (a chair's seat) is
   measured into width, depth, height and thickness, the legs into a thickness, the uppers (back,
   arms) into heights above the body (and the back into a tilt). Every face of every box is then a
   linear form in those parameters (linear.py): a face within CONTACT of a face already placed takes
   that face's form exactly, so parts in contact at the defaults stay in contact for every value;
   any other face follows the nearest placed face at a constant offset. Raising `seat_height`
   therefore moves the seat, back and arms up and lengthens the legs.
   Shapes outside the five categories get per-part sizes and positions instead.

Coordinates are in a frame centred on the body (x, y) with the floor at z = 0; the program moves
the shape back to where the input had it with one final `T`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from proc3d.extract import boxes
from proc3d.extract.boxes import F64, Box
from proc3d.extract.categories import Category, Upper, category_of
from proc3d.extract.linear import Form, vector

SNAP_DEGREES = 3.0  # a box turned less than this about each axis is axis-aligned
SYMMETRY = 0.02  # of the shape's diagonal: boxes this close to mirror images are one box, mirrored
CONTACT = 0.02  # of the shape's diagonal: parallel faces this close are one face (contact or flush)
SQUARE = 0.15  # legs whose two widths differ by less than this fraction are square
AXES = "xyz"


@dataclass
class Piece:
    """One box in the local frame: its axis-aligned bounds, and a rotation when it kept one."""

    lo: F64
    hi: F64
    rotation: F64 | None = None  # about the centre; None when axis-aligned
    size: F64 | None = None  # its own edge lengths, when rotated (lo/hi are then its bounds)

    @property
    def center(self) -> F64:
        out: F64 = (self.lo + self.hi) / 2
        return out


@dataclass
class CPart:
    name: str
    path: tuple[str, ...]
    pieces: list[Piece]
    role: str = "other"  # body, leg, upper, other
    toggle: str = ""
    mirror: tuple[str, ...] = ()  # the axes its one piece is mirrored across
    center: dict[int, Form] = field(default_factory=dict)  # the mirror planes, per mirrored axis
    lo: list[list[Form]] = field(default_factory=list)  # per piece, the forms of its three low faces
    hi: list[list[Form]] = field(default_factory=list)
    tilt: tuple[Form, Form, Form] | None = None  # a back's lean: (angle about x, pivot y, pivot z)
    generic: list[tuple[Form, Form]] = field(default_factory=list)  # outside the categories: (size, centre)


@dataclass
class Param:
    name: str
    default: float
    lo: float
    hi: float
    label: str
    group: str


def snapped(box: Box, degrees: float = SNAP_DEGREES) -> Piece:
    """The box as an axis-aligned piece when its rotation is within `degrees` of the axes."""
    lengths = np.linalg.norm(box.axes, axis=0)
    rot = boxes.nearest_rotation(box.axes / np.where(lengths > 0, lengths, 1.0))
    perm = np.zeros((3, 3))  # the signed permutation nearest the rotation: each edge's axis
    for j in range(3):
        k = int(np.argmax(np.abs(rot[:, j])))
        perm[k, j] = np.sign(rot[k, j])
    if abs(abs(np.linalg.det(perm)) - 1) < 1e-9 and max(abs(x) for x in _turns(perm.T @ rot)) <= degrees:
        size = np.abs(perm) @ lengths
        return Piece(box.center - size / 2, box.center + size / 2)
    half = np.abs(rot * lengths).sum(axis=1) / 2
    return Piece(box.center - half, box.center + half, rot, lengths)


def _turns(m: F64) -> tuple[float, float, float]:
    """A rotation's turns about x, y and z, in degrees: its rotation vector (angle times axis)."""
    cos = max(-1.0, min(1.0, (float(np.trace(m)) - 1) / 2))
    angle = math.acos(cos)
    skew = np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])
    if angle < 1e-12:
        return 0.0, 0.0, 0.0
    if math.pi - angle < 1e-6:  # half a turn: far from the axes whatever its axis
        return 180.0, 180.0, 180.0
    w = skew / (2 * math.sin(angle)) * math.degrees(angle)
    return float(w[0]), float(w[1]), float(w[2])


# ── parts ────────────────────────────────────────────────────────────────────────────────────


def _names(paths: list[tuple[str, ...]]) -> list[str]:
    """The most specific label of each part, with parents' labels added until unique."""
    from proc3d.extract.names import identifier

    depth = [1] * len(paths)
    while True:
        names = ["_".join(identifier(x) for x in p[-d:]) for p, d in zip(paths, depth, strict=True)]
        clash = {n for n in names if names.count(n) > 1}
        if not clash or all(depth[i] >= len(paths[i]) for i, n in enumerate(names) if n in clash):
            break
        depth = [d + 1 if names[i] in clash and d < len(paths[i]) else d for i, d in enumerate(depth)]
    seen: dict[str, int] = {}
    out = []
    for n in names:
        seen[n] = seen.get(n, 0) + 1
        out.append(n if seen[n] == 1 else f"{n}_{seen[n]}")
    return out


# ── symmetry ─────────────────────────────────────────────────────────────────────────────────


def _reflect(p: Piece, axis: int, c: float) -> Piece:
    lo, hi = p.lo.copy(), p.hi.copy()
    lo[axis], hi[axis] = 2 * c - p.hi[axis], 2 * c - p.lo[axis]
    return Piece(lo, hi)


def symmetric(pieces: list[Piece], tol: float) -> tuple[tuple[int, ...], Piece, F64] | None:
    """Two axis-aligned boxes mirrored across a vertical plane, or four at a rectangle's corners,
    within `tol`: (the mirrored axes, their mean box on the + side, the planes' centre)."""
    if len(pieces) not in (2, 4) or any(p.rotation is not None for p in pieces):
        return None
    c = np.mean([p.center for p in pieces], axis=0)
    candidates: tuple[tuple[int, ...], ...] = ((0, 1),) if len(pieces) == 4 else ((0,), (1,))
    for axes in candidates:
        quadrant: dict[tuple[bool, ...], Piece] = {}
        for p in pieces:
            key = tuple(bool(p.center[a] > c[a]) for a in axes)
            folded = p
            for a, positive in zip(axes, key, strict=True):
                if not positive:
                    folded = _reflect(folded, a, float(c[a]))
            quadrant[key] = folded
        if len(quadrant) != len(pieces):
            continue
        folded_all = list(quadrant.values())
        lo = np.mean([f.lo for f in folded_all], axis=0)
        hi = np.mean([f.hi for f in folded_all], axis=0)
        if all(np.abs(f.lo - lo).max() <= tol and np.abs(f.hi - hi).max() <= tol for f in folded_all):
            return axes, Piece(lo, hi), c
    return None


# ── the faces' forms ─────────────────────────────────────────────────────────────────────────


Bounds = tuple[F64, F64]


class Levels:
    """The faces placed so far, per axis: value -> form, each owned by the boxes that have it, or
    by none (the body's own faces and the floor, which every part may meet). A new face within
    `tol` of a face of a box within `tol` of its own box takes that face's value and form (a
    contact, or a flush face); any other follows the nearest such face at a constant offset."""

    def __init__(self, tol: float, grid: Callable[[float], float]) -> None:
        self.tol = tol
        self.grid = grid
        self.forms: list[dict[float, Form]] = [{}, {}, {}]
        self.shared: list[set[float]] = [set(), set(), set()]  # faces every box may meet
        self.owned: list[list[set[float]]] = []  # per box, per axis, the faces it has
        self.ids: dict[bytes, int] = {}
        self.lo: list[F64] = []
        self.hi: list[F64] = []
        self._arrays: tuple[F64, F64] | None = None
        self.obstacles: tuple[F64, F64] | None = None  # every piece's bounds, as read
        self._across: dict[tuple[bytes, int], F64] = {}

    def _id(self, box: Bounds) -> int:
        key = box[0].tobytes() + box[1].tobytes()
        if key not in self.ids:
            self.ids[key] = len(self.lo)
            self.lo.append(box[0].copy())
            self.hi.append(box[1].copy())
            self.owned.append([set(), set(), set()])
            self._arrays = None
        return self.ids[key]

    def add(self, axis: int, value: float, form: Form, owner: Bounds | None = None) -> None:
        key = round(value, 12)
        self.forms[axis].setdefault(key, form)
        if owner is None:
            self.shared[axis].add(key)
        else:
            self.owned[self._id(owner)][axis].add(key)

    def candidates(self, axis: int, box: Bounds | None) -> set[float]:
        if box is None:
            return set(self.forms[axis])
        out = set(self.shared[axis])
        if self.lo:
            if self._arrays is None:
                self._arrays = (np.array(self.lo), np.array(self.hi))
            lo, hi = self._arrays
            gap = np.maximum(lo - box[1], box[0] - hi).max(axis=1)
            for i in np.flatnonzero(gap <= self.tol):
                out |= self.owned[int(i)][axis]
        return out

    def near(self, axis: int, value: float, box: Bounds | None = None) -> tuple[float, Form] | None:
        keys = self.candidates(axis, box)
        if not keys:
            return None
        v = min(keys, key=lambda k: (abs(k - value), k))
        return v, self.forms[axis][v]

    def blocked(self, axis: int, a: float, b: float, box: Bounds | None) -> bool:
        """Whether another box lies between a face at `a` and one at `b` (a leg's top does not snap
        through a bed's frame to the mattress above it)."""
        if box is None or self.obstacles is None or abs(a - b) < 1e-9:
            return False
        lo, hi = self.obstacles
        key = (box[0].tobytes() + box[1].tobytes(), axis)
        centres = self._across.get(key)
        if centres is None:  # the other boxes it overlaps across the axis, but itself: once per box and axis
            others = [k for k in range(3) if k != axis]
            across = np.all((lo[:, others] < box[1][others] - 1e-9) & (hi[:, others] > box[0][others] + 1e-9), axis=1)
            itself = (np.abs(lo - box[0]).max(axis=1) < 1e-9) & (np.abs(hi - box[1]).max(axis=1) < 1e-9)
            centres = self._across[key] = ((lo[:, axis] + hi[:, axis]) / 2)[across & ~itself]
        return bool(np.any((centres > min(a, b) + 1e-9) & (centres < max(a, b) - 1e-9)))  # a middle in the gap

    def place(self, axis: int, value: float, snap: bool = True, box: Bounds | None = None) -> tuple[float, Form]:
        """The value (snapped) and the form of a face at `value` of the box `box`."""
        v, f, _ = self.placed(axis, value, snap, box)
        return v, f

    def placed(self, axis: int, value: float, snap: bool, box: Bounds | None) -> tuple[float, Form, bool]:
        """`place`, and whether the face snapped onto a face placed."""
        near = self.near(axis, value, box)
        if near is None:
            return self.grid(value), Form(self.grid(value)), False
        v, f = near
        if snap and abs(v - value) <= self.tol and not self.blocked(axis, value, v, box):
            return v, f, True
        offset = self.grid(value - v)
        return v + offset, f + offset, False


@dataclass
class Compact:
    text: str
    params: int
    parts: int
    compacted: int
    notes: list[str] = field(default_factory=list)


def _range(default: float, lowest: float = 0.0, highest: float = math.inf) -> tuple[float, float]:
    """0.7 to 1.5 times the default, within [lowest, highest], to 3 digits rounded
    outwards (the default, written on the grid, stays inside)."""
    lo, hi = max(default * 0.7, lowest), min(default * 1.5, highest)
    return _digits(min(lo, default), math.floor), _digits(max(hi, default), math.ceil)


def _digits(x: float, rounding: Callable[[float], float]) -> float:
    if x == 0:
        return 0.0
    scale = 10.0 ** (math.floor(math.log10(abs(x))) - 2)
    return float(f"{rounding(x / scale) * scale:.3g}")


class Builder:
    def __init__(self, diagonal: float) -> None:
        # Constants are written on a grid of a ten-thousandth of the shape (0.1 mm on a chair):
        # faces are placed on it, so sizes and centres made from them stay exact.
        self.q = 10.0 ** math.floor(math.log10(diagonal * 1e-4))
        self.levels = Levels(CONTACT * diagonal, self.grid)
        self.params: list[Param] = []
        self.tol = CONTACT * diagonal
        self.fractions: dict[tuple[int, float, float], list[float]] = {}  # per axis and gap, the fractions used

    def grid(self, x: float) -> float:
        return float(round(x / self.q) * self.q)

    # Each piece's faces are placed nearer-snap first; the other face snaps too unless that would
    # squash the box below half its size, when it keeps its size (a thin panel moves to the contact).
    def place_piece(self, part: CPart, i: int, fixed: dict[tuple[int, str], Form] | None = None) -> None:
        p = part.pieces[i]
        box = (p.lo.copy(), p.hi.copy())
        env = self.env()
        lo_forms: list[Form] = []
        hi_forms: list[Form] = []
        for a in range(3):
            lo, hi = float(p.lo[a]), float(p.hi[a])
            size = hi - lo
            f_lo = fixed.get((a, "lo")) if fixed else None
            f_hi = fixed.get((a, "hi")) if fixed else None
            if f_lo is None and f_hi is None and p.rotation is None:
                lo_v, lo_f, lo_snaps = self.levels.placed(a, lo, True, box)
                hi_v, hi_f, hi_snaps = self.levels.placed(a, hi, True, box)
                inside = self.inside(a, lo, hi, box) if part.role in ("other", "upper") else None
                if inside is not None and not lo_snaps and not hi_snaps:
                    # between two faces and touching neither: it keeps its place in proportion
                    f_lo = inside - self.grid(size / 2)
                    f_hi = f_lo + self.grid(size)
                elif abs(hi_v - hi) < abs(lo_v - lo):  # the high face is the nearer contact
                    f_hi = hi_f
                else:
                    f_lo = lo_f
            if f_lo is None and f_hi is None:  # a turned box keeps its size and moves with its low face
                f_lo = self.levels.place(a, lo, False, box)[1]
                f_hi = f_lo + self.grid(size)
            if f_lo is None:
                assert f_hi is not None
                self.levels.add(a, f_hi.value(env), f_hi, box)
                lo_v, f_lo = self.levels.place(a, lo, True, box)
                if f_hi.value(env) - lo_v < 0.5 * size:
                    f_lo = f_hi - self.grid(size)
            elif f_hi is None:
                self.levels.add(a, f_lo.value(env), f_lo, box)
                hi_v, f_hi = self.levels.place(a, hi, True, box)
                if hi_v - f_lo.value(env) < 0.5 * size:
                    f_hi = f_lo + self.grid(size)
            p.lo[a], p.hi[a] = f_lo.value(env), f_hi.value(env)
            lo_forms.append(f_lo)
            hi_forms.append(f_hi)
        part.lo.append(lo_forms)
        part.hi.append(hi_forms)
        self.register(part, lo_forms, hi_forms, p)

    def inside(self, axis: int, lo: float, hi: float, box: Bounds) -> Form | None:
        """The form of a centre at its fraction between the nearest faces below and above it (of
        boxes near it, or the body's), for a piece narrower than half the gap: a shelf between the
        bottom and the top, a stretcher between the floor and the seat, a slat between the posts."""
        keys = self.levels.candidates(axis, box)
        below = max((k for k in keys if k <= lo + 1e-9), default=None)
        above = min((k for k in keys if k >= hi - 1e-9), default=None)
        if below is None or above is None or hi - lo > 0.5 * (above - below):
            return None
        t = round(((lo + hi) / 2 - below) / (above - below), 4)
        # pieces at nearly one fraction of one gap (four stretchers, with noise) share it, so that
        # they stay level with each other when the gap changes
        used = self.fractions.setdefault((axis, below, above), [])
        t = next((u for u in used if abs(u - t) * (above - below) <= self.tol), t)
        if t not in used:
            used.append(t)
        return self.levels.forms[axis][below] * (1 - t) + self.levels.forms[axis][above] * t

    def register(self, part: CPart, lo: list[Form], hi: list[Form], p: Piece) -> None:
        """The piece's faces, and those of its mirror images (across every subset of its planes:
        four legs are one piece and three images), each owned by its own box."""
        env = self.env()
        axes = list(part.center)
        for flips in itertools.product((False, True), repeat=len(axes)):
            faces: list[tuple[tuple[float, Form], tuple[float, Form]]] = []
            for a in range(3):
                flo, fhi = (float(p.lo[a]), lo[a]), (float(p.hi[a]), hi[a])
                if a in axes and flips[axes.index(a)]:  # across the plane at the centre: low and high swap
                    c = part.center[a]
                    cv = c.value(env)
                    flo, fhi = (2 * cv - fhi[0], c * 2 - fhi[1]), (2 * cv - flo[0], c * 2 - flo[1])
                faces.append((flo, fhi))
            box = (np.array([f[0][0] for f in faces]), np.array([f[1][0] for f in faces]))
            for a, (flo, fhi) in enumerate(faces):
                self.levels.add(a, flo[0], flo[1], box)
                self.levels.add(a, fhi[0], fhi[1], box)

    def env(self) -> dict[str, float]:
        return {p.name: p.default for p in self.params}

    def param(self, name: str, default: float, label: str, group: str, rng: tuple[float, float] | None = None) -> Form:
        default = round(default, 2) if name.endswith("tilt") else self.grid(default)
        lo, hi = rng or _range(default)
        names = {p.name for p in self.params}
        unique, k = name, 1
        while unique in names:  # parts `a` and `a_size` would both have an `a_size_x`
            k += 1
            unique = f"{name}_{k}"
        self.params.append(Param(unique, default, lo, hi, label, group))
        return Form.param(unique)


def _bounds(pieces: list[Piece]) -> tuple[F64, F64]:
    lo: F64 = np.min([p.lo for p in pieces], axis=0)
    hi: F64 = np.max([p.hi for p in pieces], axis=0)
    return lo, hi


def _has(path: tuple[str, ...], labels: tuple[str, ...]) -> bool:
    return any(x.strip().lower() in labels for x in path)


def build_compact(
    root_label: str, leaf_groups: list[tuple[tuple[str, ...], list[Box]]], symmetry: bool = True
) -> tuple[list[CPart], list[Param], F64, Category | None, int, float]:
    """The compact model of a shape: its parts with their faces' forms, the parameters, the frame's
    origin (where the input had the body's centre and the floor), the category, the number of
    boxes symmetry wrote as copies, and the grid constants are written on."""
    names = _names([p for p, _ in leaf_groups])
    parts = [CPart(n, p, [snapped(b) for b in bs]) for n, (p, bs) in zip(names, leaf_groups, strict=True)]
    allp = [x for part in parts for x in part.pieces]
    lo, hi = _bounds(allp)
    diagonal = max(float(np.linalg.norm(hi - lo)), 1e-9)
    cat = category_of(root_label)
    body = [p for p in parts if cat is not None and _has(p.path, cat.body)]
    if not body or any(x.rotation is not None for p in body for x in p.pieces):
        cat, body = None, []  # no body, or one turned off the axes: its faces are not the frame's
    ref = _bounds([x for p in body for x in p.pieces]) if body else (lo, hi)
    b = Builder(diagonal)
    origin = np.array([b.grid(float(x)) for x in ((ref[0][0] + ref[1][0]) / 2, (ref[0][1] + ref[1][1]) / 2, lo[2])])
    for part in parts:
        for x in part.pieces:
            x.lo, x.hi = x.lo - origin, x.hi - origin
    leans: dict[str, tuple[float, float]] = {}
    for up in cat.uppers if cat is not None else ():
        members = [x for p in parts if p not in body and _has(p.path, (up.label,)) for x in p.pieces]
        if up.tilt and members:  # upright first, so that a leaning back's pieces can be mirrored
            ulo, uhi = _bounds(members)
            side = 1.0 if (ulo[1] + uhi[1]) / 2 >= 0 else -1.0
            lean, upright = _untilt(members, side)
            for x, u in zip(members, upright, strict=True):
                x.lo, x.hi, x.rotation, x.size = u.lo, u.hi, u.rotation, u.size
            leans[up.name] = (lean, side)
    body_bounds = _bounds([x for p in body for x in p.pieces]) if body else (lo, hi)  # before symmetry folds
    copies = 0
    for part in parts:
        sym = symmetric(part.pieces, SYMMETRY * diagonal) if symmetry and cat is not None else None
        if sym is not None:
            axes, piece, _ = sym
            copies += len(part.pieces) - 1
            part.pieces = [piece]
            part.mirror = tuple(AXES[a] for a in axes)
            part.center = {a: Form(float(sym[2][a])) for a in axes}  # placed again below
        if cat is not None and part not in body:  # the body is never switched off
            part.toggle = next((name for label, name in cat.toggles if _has(part.path, (label,))), "")
    every = [x for p in parts for x in p.pieces]
    every += [_reflect(p.pieces[0], AXES.index(ax), 0.0) for p in parts for ax in p.mirror]  # roughly: the images
    b.levels.obstacles = (np.array([x.lo for x in every]), np.array([x.hi for x in every]))
    b.levels.add(2, 0.0, Form(0.0))  # the floor
    b.levels.add(0, 0.0, Form(0.0))  # the body's centre planes (two doors meet there)
    b.levels.add(1, 0.0, Form(0.0))
    if cat is None:
        _generic(b, parts)
    else:
        _semantic(b, parts, body, body_bounds, cat, leans)
        _narrow(b, parts)
    return parts, b.params, origin, cat, copies, b.q


KEEP = 0.25  # a parameter's range ends where a box it sizes would shrink below this part of its size


def _narrow(b: Builder, parts: list[CPart]) -> None:
    """Each parameter's range, narrowed so that no box's size goes below KEEP of its size at the
    defaults when that parameter alone moves (sizes are linear in it: the bound is exact)."""
    env = b.env()
    sizes = [hi[a] - lo[a] for part in parts for lo, hi in zip(part.lo, part.hi, strict=True) for a in range(3)]
    for p in b.params:
        for s in sizes:
            k = dict(s.terms).get(p.name, 0.0)
            s0 = s.value(env)
            if abs(k) < 1e-12 or s0 <= 0:
                continue
            bound = p.default - (1 - KEEP) * s0 / k
            if k > 0 and bound > p.lo:
                p.lo = min(_digits(bound, math.ceil), p.default)
            elif k < 0 and bound < p.hi:
                p.hi = max(_digits(bound, math.floor), p.default)


def _centre_forms(b: Builder, part: CPart) -> None:
    """The forms of a mirrored part's planes: the frame's centre when within tolerance of it (its
    copies move by the difference), else following the nearest face placed."""
    for a, c in list(part.center.items()):
        v = c.const
        if abs(v) <= b.tol:
            part.pieces[0].lo[a] -= v
            part.pieces[0].hi[a] -= v
            part.center[a] = Form(0.0)
        else:
            part.center[a] = b.levels.place(a, v, snap=False)[1]


def _semantic(
    b: Builder,
    parts: list[CPart],
    body: list[CPart],
    bounds: Bounds,
    cat: Category,
    leans: dict[str, tuple[float, float]],
) -> None:
    blo, bhi = bounds
    on_floor = blo[2] <= b.tol
    width = b.param(cat.width, float(bhi[0] - blo[0]), _title(cat.width), cat.body_name)
    depth = b.param(cat.depth, float(bhi[1] - blo[1]), _title(cat.depth), cat.body_name)
    # Ranges keep whatever holds the body up at least a quarter of its length
    h, t = float(bhi[2]), float(bhi[2] - blo[2])
    clear = h - t
    height = b.param(
        cat.height, h, _title(cat.height), cat.body_name, _range(h, lowest=h - 0.75 * clear if clear > 0 else 0)
    )
    bottom = Form(0.0)
    if not on_floor:
        bottom = height - b.param(
            cat.thickness, t, _title(cat.thickness), cat.body_name, _range(t, highest=t + 0.75 * clear)
        )
    b.levels.add(0, float(blo[0]), width * -0.5)
    b.levels.add(0, float(bhi[0]), width * 0.5)
    b.levels.add(1, float(blo[1]), depth * -0.5)
    b.levels.add(1, float(bhi[1]), depth * 0.5)
    b.levels.add(2, float(bhi[2]), height)
    b.levels.add(2, 0.0 if on_floor else float(blo[2]), bottom)
    for part in body:
        part.role = "body"
        _place_part(b, part)
    legs = [
        p
        for p in parts
        if p.role == "other"
        and p.path[-1].strip().lower() in cat.legs
        and all(x.rotation is None and x.hi[2] <= blo[2] + b.tol for x in p.pieces)
    ]
    if legs and not on_floor:
        _legs(b, legs)
    for up in cat.uppers:
        members = [p for p in parts if p.role == "other" and _has(p.path, (up.label,))]
        if members:
            _upper(
                b, members, up, height, float(bhi[2]), (float(blo[1]), float(bhi[1])), leans.get(up.name, (0.0, 1.0))
            )
    rest = [p for p in parts if p.role == "other"]
    rest.sort(key=lambda p: _gap(_bounds(p.pieces), (blo, bhi)))
    for part in rest:
        _place_part(b, part)


def _gap(a: tuple[F64, F64], b: tuple[F64, F64]) -> float:
    return float(np.maximum(np.maximum(a[0] - b[1], b[0] - a[1]), 0).max())


def _place_part(b: Builder, part: CPart, fixed: list[dict[tuple[int, str], Form]] | None = None) -> None:
    _centre_forms(b, part)
    for i in range(len(part.pieces)):
        b.place_piece(part, i, fixed[i] if fixed else None)


def _legs(b: Builder, legs: list[CPart]) -> None:
    pieces = [x for p in legs for x in p.pieces]
    sizes = np.array([x.hi - x.lo for x in pieces])
    square = all(abs(s[0] - s[1]) <= SQUARE * max(s[0], s[1]) for s in sizes)
    t = float(sizes[:, :2].mean())
    thickness = b.param("leg_thickness", t, "Leg thickness", "legs")
    for part in legs:
        part.role = "leg"
        _centre_forms(b, part)
        for i, p in enumerate(part.pieces):
            fixed: dict[tuple[int, str], Form] = {}
            for a in (0, 1):
                # the outer face (away from the centre) stays; the inner follows the thickness
                ratio = 1.0 if square else float(p.hi[a] - p.lo[a]) / t
                c = part.center[a].value(b.env()) if a in part.center else 0.0
                box = (p.lo.copy(), p.hi.copy())
                if abs(p.hi[a] - c) >= abs(p.lo[a] - c):
                    f = b.levels.place(a, float(p.hi[a]), True, box)[1]
                    fixed[(a, "hi")], fixed[(a, "lo")] = f, f - thickness * ratio
                else:
                    f = b.levels.place(a, float(p.lo[a]), True, box)[1]
                    fixed[(a, "lo")], fixed[(a, "hi")] = f, f + thickness * ratio
            b.place_piece(part, i, fixed)


def _upper(
    b: Builder,
    members: list[CPart],
    up: Upper,
    height: Form,
    top: float,
    body_y: tuple[float, float],
    lean: tuple[float, float],
) -> None:
    """An upper's top is the body's top plus its height parameter. A back leans about its bottom
    edge: the rear one when it stands on the body, the front one when it stands behind it."""
    pieces = [x for p in members for x in p.pieces]
    tilt_default, side = lean
    lo, hi = _bounds(pieces)
    if hi[2] - top <= b.tol and not up.tilt:
        return  # not above the body (arms at the seat's sides, below it): placed like any part
    h = b.param(up.height, float(hi[2] - top), _title(up.height), up.name)
    top_form = height + h
    b.levels.add(2, float(hi[2]), top_form)
    for part in members:
        part.role = "upper"
    if not up.tilt:
        for part in members:
            _place_part(b, part)
        return
    behind = (lo[1] >= body_y[1] - b.tol) if side > 0 else (hi[1] <= body_y[0] + b.tol)
    rng = (float(min(0.0, math.floor(tilt_default))), float(max(30.0, round(tilt_default + 15))))
    tilt = b.param(up.tilt, tilt_default, _title(up.tilt), up.name, rng)
    for part in members:
        _place_part(b, part)
    # The pivot: the back's bottom, on its rear face (standing on the body; leaning back then
    # lifts its front edge) or its front face (standing behind the body).
    faces = [face for part in members for face in zip(part.lo, part.hi, strict=True)]  # (low, high) per piece
    env = b.env()
    low_z = min((lo[2] for lo, _ in faces), key=lambda f: f.value(env))
    if (side > 0) != behind:
        pivot_y = max((hi[1] for _, hi in faces), key=lambda f: f.value(env))
    else:
        pivot_y = min((lo[1] for lo, _ in faces), key=lambda f: f.value(env))
    for part in members:
        part.tilt = (tilt * (-side), pivot_y, low_z)


def _untilt(pieces: list[Piece], side: float) -> tuple[float, list[Piece]]:
    """The lean of a back (degrees, positive leaning away from the body), and its pieces turned
    upright about its lowest edge, when every piece leans by the same angle about x."""
    angles = []
    for p in pieces:
        if p.rotation is None:
            angles.append(0.0)
            continue
        j = int(np.argmax(np.abs(p.rotation[2, :])))
        u = p.rotation[:, j] * np.sign(p.rotation[2, j])
        angles.append(math.degrees(math.atan2(-u[1], u[2])))  # Rx(θ) takes z to (0, -sin θ, cos θ)
    if not angles or max(angles) - min(angles) > SNAP_DEGREES or abs(float(np.mean(angles))) <= SNAP_DEGREES:
        return 0.0, pieces
    theta = float(np.mean(angles))
    r = _rx(-theta)
    out = []
    corners = []
    for p in pieces:
        rot = r @ p.rotation if p.rotation is not None else r
        size = p.size if p.size is not None else p.hi - p.lo
        corners.append(
            np.array(
                [p.center + (p.rotation if p.rotation is not None else np.eye(3)) @ (s * size) for s in boxes.SIGNS]
            )
        )
        out.append(snapped(Box(p.center, rot * size)))
    pts = np.concatenate(corners)
    low = pts[np.lexsort((-side * pts[:, 1], pts[:, 2]))[0]]  # the lowest corner (rear-most of ties)
    pivot = np.array([0.0, low[1], low[2]])
    upright = []
    for p, u in zip(pieces, out, strict=True):
        c = pivot + r @ (p.center - pivot)
        half = (u.hi - u.lo) / 2
        upright.append(Piece(c - half, c + half, u.rotation, u.size))
    lean = -theta * side  # Rx(-θ·side) leans the top away from the body
    return lean, upright


def _rx(degrees: float) -> F64:
    t = math.radians(degrees)
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def _generic(b: Builder, parts: list[CPart]) -> None:
    """Outside the five categories: each part's size and position are parameters."""
    for part in parts:
        lo, hi = _bounds(part.pieces)
        size, c = hi - lo, (lo + hi) / 2
        reach = float(np.linalg.norm(size))
        for a in range(3):
            s = b.param(f"{part.name}_size_{AXES[a]}", float(size[a]), f"Size {AXES[a]}", part.name)
            at = b.param(f"{part.name}_{AXES[a]}", float(c[a]), f"Position {AXES[a]}", part.name, _around(c[a], reach))
            part.generic.append((s, at))


def _around(v: float | np.floating[Any], reach: float) -> tuple[float, float]:
    r = max(reach, 1e-3)
    return _digits(min(float(v) - r, float(v)), math.floor), _digits(max(float(v) + r, float(v)), math.ceil)


def _title(name: str) -> str:
    return name.replace("_", " ").capitalize()


# ── the program ──────────────────────────────────────────────────────────────────────────────


def _piece_text(p: Piece, lo: list[Form], hi: list[Form], shift: list[Form] | None = None) -> str:
    """`cube(size=…) |> T(…)` for an axis-aligned piece (`R` too for a turned one), its centre less
    `shift` (a mirror plane or a pivot the caller moves it back to)."""
    centre = [(lo[a] + hi[a]) * 0.5 - (shift[a] if shift else Form()) for a in range(3)]
    if p.rotation is None:
        size = vector((hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]))
        expr = f"cube(size={size})"
    else:
        assert p.size is not None
        expr = f"cube(size={boxes.vec(p.size)})"
        angles = [math.degrees(x) for x in boxes.euler_xyz(p.rotation)]
        if any(abs(x) > 1e-9 for x in angles):
            expr += f" |> R{boxes.vec(angles)}"
    if any(not c.is_zero() for c in centre):
        expr += f" |> T{vector((centre[0], centre[1], centre[2]))}"
    return expr


def part_text(part: CPart, tilted: bool = True) -> str:
    """The part's expression; without its lean (`tilted` false) when its unit leans as a whole."""
    if part.generic:
        blo, bhi = _bounds(part.pieces)
        c = (blo + bhi) / 2
        size = bhi - blo
        inner = [
            _piece_text(
                p, [Form(float(p.lo[a] - c[a])) for a in range(3)], [Form(float(p.hi[a] - c[a])) for a in range(3)]
            )
            for p in part.pieces
        ]
        body = inner[0] if len(inner) == 1 else f"join({', '.join(inner)})"
        scale = ", ".join(
            f"{s.text()} / {boxes.num(float(size[a]))}" if size[a] > 1e-12 else "1"
            for a, (s, _) in enumerate(part.generic)
        )
        return f"{body} |> S({scale}) |> T{vector((part.generic[0][1], part.generic[1][1], part.generic[2][1]))}"
    shift: list[Form] = [Form(), Form(), Form()]
    if part.tilt is not None:
        shift = [Form(), part.tilt[1], part.tilt[2]]
    for a, plane in part.center.items():
        shift[a] = plane
    if part.mirror == ("x", "y"):
        p, lo, hi = part.pieces[0], part.lo[0], part.hi[0]
        centre = [(lo[a] + hi[a]) * 0.5 - shift[a] for a in range(3)]
        corners = f"rectangle({(centre[0] * 2).text()}, {(centre[1] * 2).text()})"
        flat = [Form(), Form(), lo[2]]
        half = [(hi[a] - lo[a]) * 0.5 for a in range(2)]
        leg = _piece_text(p, [half[0] * -1, half[1] * -1, flat[2]], [half[0], half[1], hi[2]])
        expr = f"instance({corners}, {leg})"
    else:
        texts = [_piece_text(p, lo, hi, shift) for p, lo, hi in zip(part.pieces, part.lo, part.hi, strict=True)]
        expr = texts[0] if len(texts) == 1 else f"join({', '.join(texts)})"
        for axis in part.mirror:
            expr = f'mirror({expr}, axis="{axis}")'
    if part.tilt is not None:  # the pivot is in the lean, here or (not `tilted`) on the unit
        if tilted:
            expr += lean(part.tilt)
        shift = [shift[0], Form(), Form()]
    if any(not f.is_zero() for f in shift):
        expr += f" |> T{vector((shift[0], shift[1], shift[2]))}"
    return expr


def lean(tilt: tuple[Form, Form, Form]) -> str:
    """A back's lean about its pivot (the program places it upright with the pivot at 0 first)."""
    t = f" |> R({tilt[0].text()}, 0, 0)"
    if not (tilt[1].is_zero() and tilt[2].is_zero()):
        t += f" |> T(0, {tilt[1].text()}, {tilt[2].text()})"
    return t


def _rename(parts: list[CPart], cat: Category | None, taken: set[str]) -> None:
    """A role with one part takes the role's name (seat, legs, back); names stay unique and apart
    from the parameters'."""
    if cat is not None:
        roles: dict[str, list[CPart]] = {}
        for part in parts:
            key = part.role
            if part.role == "upper":
                key += ":" + next((u.name for u in cat.uppers if _has(part.path, (u.label,))), "")
            roles.setdefault(key, []).append(part)
        wanted = {"body": cat.body_name, "leg": "legs"} | {f"upper:{u.name}": u.name for u in cat.uppers}
        for key, members in roles.items():
            if len(members) == 1 and key in wanted:
                members[0].name = wanted[key]
    switches = {p.toggle for p in parts if p.toggle}
    taken = taken | {f"{t}_on" for t in switches}
    used: set[str] = set()
    for part in parts:
        n = part.name
        # a switch's unit is named by the switch: no other part may take that name
        while n in used or n in taken or (n in switches and n != part.toggle):
            n += "_part"
        part.name = n
        used.add(n)


def write(
    name: str,
    source: str,
    notes: list[str],
    root_label: str,
    leaf_groups: list[tuple[tuple[str, ...], list[Box]]],
    symmetry: bool = True,
) -> Compact:
    from proc3d.extract.names import comment, string

    parts, params, origin, cat, copies, q = build_compact(root_label, leaf_groups, symmetry)
    _rename(parts, cat, {p.name for p in params})
    toggles: dict[str, tuple[str, ...]] = {}
    for part in parts:
        if part.toggle and part.toggle not in toggles:
            label = next(label for label, n in cat.toggles if n == part.toggle) if cat else ""
            cut = next((i for i, x in enumerate(part.path) if x.strip().lower() == label), len(part.path) - 1)
            toggles[part.toggle] = part.path[: cut + 1]
    leaves = sum(len(bs) for _, bs in leaf_groups)
    kind = f"a {cat.root.replace('_', ' ')}" if cat else "outside the five categories: per-part sizes and positions"
    header = [
        f"# {name}.pcg — extracted by pcgc extract (compact) from {comment(source)}",
        f"# {leaves} boxes in {len(parts)} parts, {kind}",
    ]
    header += [f"# note: {comment(n)}" for n in notes]
    for part in parts:
        extra = {("x", "y"): " (4, at a rectangle's corners)", ("x",): " (2, mirrored)", ("y",): " (2, mirrored)"}
        header.append(f"# {part.toggle or part.name}: {comment(' / '.join(part.path))}{extra.get(part.mirror, '')}")
    lines = []
    for p in params:
        default = boxes.num(p.default)
        default += "" if any(c in default for c in ".e") else ".0"  # a float parameter, even when whole
        lines.append(f'in {p.name} = {default} [{boxes.num(p.lo)}, {boxes.num(p.hi)}] "{string(p.label)}" @{p.group}')
    for t, path in toggles.items():
        where = string(" / ".join(path))
        lines.append(f'in {t}_on = true "{string(_title(t))}" "{where}" @{t}')
    units: dict[str, list[CPart]] = {}
    for part in parts:  # a switch's parts are one line: one switch, one lean
        units.setdefault(part.toggle or part.name, []).append(part)
    body, joined = [], []
    for unit, members in units.items():
        if len(members) == 1:
            body.append(f"{unit} = {part_text(members[0])}")
        else:
            tilt = members[0].tilt
            inner = ", ".join(part_text(m, tilted=False) for m in members)
            body.append(f"{unit} = join({inner})" + (lean(tilt) if tilt is not None else ""))
        joined.append(f"switch({members[0].toggle}_on, {unit})" if members[0].toggle else unit)
    out = joined[0] if len(joined) == 1 else f"join({', '.join(joined)})"
    if np.abs(origin).max() > 1e-12:  # every digit down to the grid: a shape far from the origin
        decimals = max(0, round(-math.log10(q)))
        at = [f"{float(x):.{decimals}f}".rstrip("0").rstrip(".") or "0" for x in origin]
        out += f" |> T({', '.join('0' if a in ('-0', '') else a for a in at)})"
    text = "\n".join([*header, *lines, "", *body, f"out {out}", ""])
    return Compact(text, len(params) + len(toggles), len(parts), copies, notes)
