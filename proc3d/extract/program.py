"""The Proc3D paper's construction: a part hierarchy becomes a PCG program with editable parts.

- The tree is walked from the root. Each leaf is a cube turned and moved onto its box.
- Siblings with the same label merge into one child (four `leg`s are one `leg` part).
- Each part is the join of its children, scaled, turned and moved about its own centre by its
  parameters: S `<part>_scale` (uniform), R `<part>_angle` (degrees about the vertical, the edit
  furniture needs; PCG vector parameters take no range, so the sliders are numbers), T
  `<part>_x`, `<part>_y`, `<part>_z`; so editing a parent carries its children along. It is
  switched by `<part>_on`: turning off `chair_arm` removes all of its sub-parts. The root turns
  the whole shape by `rotation`.
- Names come from the labels, made unique by their parents' labels where a label repeats
  (`chair_back_bar`, `chair_base_bar`), and are stable: the same hierarchy gives the same program.
- With symmetry (the hierarchy's ROT_SYM / TRANS_SYM / REF_SYM edges between merged siblings), a
  group whose boxes are one box and its mirror images across the group centre's planes, or a
  row of equal boxes at equal steps, is written as one box with `mirror` or `array` when that
  reproduces every box's corners within 1e-6.

At the defaults every parameter is the identity, so the program's mesh has the boxes' corners.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from proc3d.extract import boxes
from proc3d.extract.boxes import F64, Box
from proc3d.extract.hierarchy import Hierarchy, Part
from proc3d.extract.names import comment, identifier, string
from proc3d.lang.parser import MAX_SOURCE_BYTES

SYMMETRY = frozenset({"ROT_SYM", "TRANS_SYM", "REF_SYM"})


@dataclass
class Group:
    """Siblings merged by label: their leaf boxes and their merged children."""

    label: str
    path: tuple[str, ...]
    boxes: list[Box] = field(default_factory=list)
    children: list[Group] = field(default_factory=list)
    symmetric: bool = False  # a symmetry edge links the merged siblings
    name: str = ""

    def all_boxes(self) -> list[Box]:
        return [*self.boxes, *(b for c in self.children for b in c.all_boxes())]


@dataclass
class Extracted:
    text: str
    name: str
    leaves: int
    parts: int
    params: int
    compacted: int = 0  # boxes written as mirror or array copies instead of their own line
    plain_chars: int = 0  # the program's length without symmetry, when symmetry shortened it
    notes: list[str] = field(default_factory=list)


def merge(children: list[Part], edges: list[tuple[str, int, int]], path: tuple[str, ...]) -> list[Group]:
    order: dict[str, Group] = {}
    members: dict[str, list[int]] = {}
    for i, child in enumerate(children):
        g = order.setdefault(child.label, Group(child.label, (*path, child.label)))
        members.setdefault(child.label, []).append(i)
        if child.box is not None and not child.children:
            g.boxes.append(child.box)
    for label, g in order.items():
        idx = set(members[label])
        g.symmetric = len(idx) > 1 and any(k in SYMMETRY and a in idx and b in idx for k, a, b in edges)
        grandchildren = [gc for i in members[label] for gc in children[i].children]
        # Edges index one node's children: they hold only when a single node contributes.
        only = members[label][0] if len(members[label]) == 1 else None
        grand_edges = [(e.kind, e.a, e.b) for e in children[only].edges] if only is not None else []
        g.children = merge(grandchildren, grand_edges, g.path)
    return list(order.values())


def leaf_parts(groups: list[Group]) -> list[tuple[tuple[str, ...], list[Box]]]:
    """The groups that hold boxes, anywhere in the tree: (path, boxes), in order. Compact style's
    parts: the levels between the root and the leaves are not parts."""
    out: list[tuple[tuple[str, ...], list[Box]]] = []
    for g in groups:
        if g.boxes:
            out.append((g.path, list(g.boxes)))
        out += leaf_parts(g.children)
    return out


def collapse(groups: list[Group]) -> list[Group]:
    """Single-child chains become their most specific part (chair_back / back_surface /
    back_single_surface is the part back_single_surface, its full path in its switch's label)."""
    out = []
    for g in groups:
        while not g.boxes and len(g.children) == 1:
            g = g.children[0]
        g.children = collapse(g.children)
        out.append(g)
    return out


def name_groups(groups: list[Group]) -> None:
    """Unique identifiers: a label's own name, or with its parents' labels until unique."""
    flat: list[Group] = []
    stack = list(groups)
    while stack:
        g = stack.pop(0)
        flat.append(g)
        stack += g.children
    depth = {id(g): 1 for g in flat}
    while True:
        names = {id(g): "_".join(identifier(x) for x in g.path[-depth[id(g)] :]) for g in flat}
        counts: dict[str, int] = {}
        for n in names.values():
            counts[n] = counts.get(n, 0) + 1
        clashes = [g for g in flat if counts[names[id(g)]] > 1 and depth[id(g)] < len(g.path)]
        if not clashes:
            break
        for g in clashes:
            depth[id(g)] += 1
    seen: dict[str, int] = {}
    for g in flat:
        n = names[id(g)]
        seen[n] = seen.get(n, 0) + 1
        g.name = n if seen[n] == 1 else f"{n}_{seen[n]}"  # the same path twice (merged away), kept apart


def _center(bs: list[Box]) -> F64:
    pts = np.concatenate([b.corners() for b in bs])
    out: F64 = (pts.min(0) + pts.max(0)) / 2
    return out


def _same_corners(a: list[Box], b: list[Box], tol: float = 1e-6) -> bool:
    pa = np.concatenate([x.corners() for x in a])
    pb = np.concatenate([x.corners() for x in b])
    if len(pa) != len(pb):
        return False
    d = np.linalg.norm(pa[:, None] - pb[None], axis=2)
    return bool(d.min(axis=1).max() <= tol and d.min(axis=0).max() <= tol)


def symmetric_form(bs: list[Box]) -> tuple[str, int] | None:
    """One box and `mirror` (across the group centre's planes) or `array`, when it reproduces the
    boxes; with the number of boxes it saves writing."""
    if len(bs) < 2:
        return None
    c = _center(bs)
    first = min(bs, key=lambda b: tuple(np.round(b.center, 9)))
    local = Box(first.center - c, first.axes)
    flips = {"x": np.diag([-1.0, 1, 1]), "y": np.diag([1.0, -1, 1]), "z": np.diag([1.0, 1, -1])}
    for axes in (("x",), ("y",), ("z",), ("x", "y"), ("x", "z"), ("y", "z")):
        if len(bs) != 2 ** len(axes):
            continue
        copies = [local]
        for a in axes:
            copies += [x.transformed(flips[a]) for x in copies]
        if _same_corners([Box(x.center + c, x.axes) for x in copies], bs):
            expr = boxes.pcg(local)
            for a in axes:
                expr = f'mirror({expr}, axis="{a}")'
            return f"{expr} |> T{boxes.vec(c)}", len(bs) - 1
    ordered = sorted(bs, key=lambda b: tuple(np.round(b.center, 9)))
    step = ordered[1].center - ordered[0].center
    row = [Box(ordered[0].center + k * step, ordered[0].axes) for k in range(len(bs))]
    if _same_corners(row, bs):
        return f"array({boxes.pcg(ordered[0])}, {len(bs)}, {boxes.vec(step)})", len(bs) - 1
    return None


class _Writer:
    def __init__(self, symmetry: bool) -> None:
        self.symmetry = symmetry
        self.params: list[str] = []
        self.lines: list[str] = []
        self.compacted = 0

    def group(self, g: Group, diagonal: float, parent: F64) -> str:
        """The part's line, its boxes and sub-parts placed about its centre `c` and the part moved
        to `c` relative to its parent's centre: no transform cancels another."""
        parts: list[str] = []
        c = _center(g.all_boxes())
        local = [Box(b.center - c, b.axes) for b in g.boxes]
        sym = symmetric_form(local) if self.symmetry and g.symmetric else None
        if sym is not None:
            parts.append(sym[0])
            self.compacted += sym[1]
        else:
            parts += [boxes.pcg(b) for b in local]
        for child in g.children:
            parts.append(f"switch({child.name}_on, {self.group(child, diagonal, c)})")
        body = parts[0] if len(parts) == 1 else f"join({', '.join(parts)})"
        reach = f"{max(diagonal / 2, 1e-3):.3g}"
        title = string(" / ".join(g.path))
        n = g.name
        self.params += [
            f'in {n}_on = true "{title}" @{n}',
            f'in {n}_x = 0.0 [-{reach}, {reach}] "Move x" @{n}',
            f'in {n}_y = 0.0 [-{reach}, {reach}] "Move y" @{n}',
            f'in {n}_z = 0.0 [-{reach}, {reach}] "Move z" @{n}',
            f'in {n}_angle = 0.0 [-180, 180] "Turn" @{n}',
            f'in {n}_scale = 1.0 [0.25, 4] "Scale" @{n}',
        ]
        at = ", ".join(
            f"{n}_{axis}"
            + (f" {'-' if v < 0 else '+'} {boxes.num(abs(float(v)))}" if boxes.num(float(v)) != "0" else "")
            for axis, v in zip("xyz", c - parent, strict=True)
        )
        self.lines.append(f"{n} = {body} |> S({n}_scale) |> R(0, 0, {n}_angle) |> T({at})")
        return n


def build(
    h: Hierarchy, name: str, symmetry: bool = True, readable: bool = True, style: str = "compact", verify: bool = False
) -> Extracted:
    """The program of `h` in `style` (compact or exact); with `readable`, refused (ExtractError)
    when pcgc could not read it back for its size, and with `verify` when it does not check (a
    parse and type check: about as long again as extracting, so a batch leaves it to its tests)."""
    root = h.root
    notes = [*h.notes, *label_notes(root)]
    groups = merge(root.children, [(e.kind, e.a, e.b) for e in root.edges], (root.label,)) if root.children else []
    if style == "compact":
        from proc3d.extract import compact

        own: list[tuple[tuple[str, ...], list[Box]]] = [((root.label,), [root.box])] if root.box is not None else []
        leaf_groups = own + leaf_parts(groups)
        if not leaf_groups:
            from proc3d.extract.hierarchy import ExtractError

            raise ExtractError("the hierarchy has no leaf boxes")
        c = compact.write(name, h.source, notes, root.label, leaf_groups, symmetry)
        _check_size(c.text, sum(len(b) for _, b in leaf_groups), readable, verify)
        out = Extracted(
            c.text, name, sum(len(b) for _, b in leaf_groups), c.parts, c.params, c.compacted, notes=c.notes
        )
        return out  # (its length without symmetry is not measured: that would build it twice)
    groups = collapse(groups)
    top = Group(root.label, (root.label,), [root.box] if root.box is not None else [], groups)
    name_groups(groups)
    all_boxes = top.all_boxes()
    if not all_boxes:
        from proc3d.extract.hierarchy import ExtractError

        raise ExtractError("the hierarchy has no leaf boxes")
    pts = np.concatenate([b.corners() for b in all_boxes])
    diagonal = float(np.linalg.norm(pts.max(0) - pts.min(0)))
    w = _Writer(symmetry)
    zero = np.zeros(3)
    parts = [boxes.pcg(b) for b in top.boxes] + [f"switch({g.name}_on, {w.group(g, diagonal, zero)})" for g in groups]
    body = parts[0] if len(parts) == 1 else f"join({', '.join(parts)})"
    legend = "# Each part: <part>_on shows it; _x, _y, _z move it; _angle turns it (degrees about the vertical"
    legend += " through its centre); _scale scales it about its centre. Sub-parts follow their parent."
    header = [
        f"# {name}.pcg — extracted by pcgc extract (exact) from {comment(h.source)}",
        f"# {len(root.leaves())} leaf boxes in {_count(groups)} parts; every parameter is the identity at its default.",
    ]
    header += [f"# note: {comment(n)}" for n in notes]
    header.append(legend)
    rot = 'in rotation = 0.0 [-180, 180] "Rotation" "Turns the whole shape about the vertical, in degrees" @shape'
    text = "\n".join([*header, rot, *w.params, "", *w.lines, f"out {body} |> R(0, 0, rotation)", ""])
    _check_size(text, len(all_boxes), readable, verify)
    out = Extracted(text, name, len(all_boxes), _count(groups), len(w.params) + 1, w.compacted, notes=list(notes))
    if symmetry and w.compacted:
        out.plain_chars = len(build(h, name, symmetry=False, readable=False, style="exact").text)  # only measured
    return out


def label_notes(root: Part) -> list[str]:
    """A note for a root label outside the five categories, and for each label PartNet does not
    use under the root's category (reported, not refused: the part is extracted by its label)."""
    from proc3d.extract.categories import category_of
    from proc3d.extract.labels import known_labels

    notes = []
    if category_of(root.label) is None:
        notes.append(f"the root label {root.label!r} is none of the five categories: per-part sizes and positions")
    known = known_labels(root.label)
    if known is not None:
        unknown: list[str] = []
        stack = list(root.children)
        while stack:
            p = stack.pop(0)
            if p.label not in known and p.label not in unknown:
                unknown.append(p.label)
            stack += p.children
        shown = ", ".join(repr(x) for x in unknown[:8]) + (f" and {len(unknown) - 8} more" if len(unknown) > 8 else "")
        if unknown:
            word = "label" if len(unknown) == 1 else "labels"
            notes.append(f"unknown {word} {shown}: not PartNet's {root.label} labels")
    return notes


def _check_size(text: str, boxes_: int, readable: bool, verify: bool = False) -> None:
    """With `readable`, refuse a program pcgc could not read back: too long (PCG006); with
    `verify`, one that does not check (a bug here, never the input's fault; nothing is written)."""
    if not readable:
        return
    from proc3d.diagnostics import PCGError, Source
    from proc3d.driver import check_source
    from proc3d.extract.hierarchy import ExtractError

    size = len(text.encode("utf-8"))
    if size > MAX_SOURCE_BYTES:
        raise ExtractError(
            f"its program would be {size:,} bytes ({boxes_:,} boxes), over the {MAX_SOURCE_BYTES:,} bytes pcgc reads"
        )
    if not verify:
        return
    try:
        check_source(Source(text, "extracted.pcg"))
    except PCGError as err:
        d = err.diagnostics[0]
        raise ExtractError(
            f"the program it makes does not check ({d.code} {d.message}): a bug in pcgc extract"
        ) from None


def _count(groups: list[Group]) -> int:
    return sum(1 + _count(g.children) for g in groups)
