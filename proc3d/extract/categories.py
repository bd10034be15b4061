"""The five furniture categories of the Proc3D paper, as compact extraction reads them.

Each category names, by PartNet label:
- its body: the part everything else is placed against (a chair's seat, a table's top, a bed's
  sleeping area, a cabinet's frame, a trash can's container), measured into four parameters:
  width (x), depth (y), height (of its top above the floor), thickness (its own height; only
  when something holds it above the floor);
- its legs: parts standing on the floor under the body, measured into one thickness;
- its uppers: parts rising from the body, each measured into a height above the body's top (and a
  chair's back into a tilt);
- its toggles: the parts a user switches on and off, each with one switch for all of its pieces.

A label matches anywhere in a part's path (chair / chair_base / regular_leg_base / leg is a leg).
This table is the one place these facts are written; docs/extract.md's table lists them and
tests/test_extract_compact.py checks that it names every one.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Upper:
    label: str
    name: str  # the part's name in the program and the prefix of its parameters
    height: str  # its top above the body's top
    tilt: str = ""  # a lean back about the body's width axis, in degrees


@dataclass(frozen=True)
class Category:
    root: str  # the root label
    body: tuple[str, ...]
    body_name: str
    width: str
    depth: str
    height: str
    thickness: str
    legs: tuple[str, ...] = ("leg",)
    uppers: tuple[Upper, ...] = ()
    toggles: tuple[tuple[str, str], ...] = ()  # (label, switch name)


CATEGORIES: tuple[Category, ...] = (
    Category(
        "chair",
        ("chair_seat",),
        "seat",
        "seat_width",
        "seat_depth",
        "seat_height",
        "seat_thickness",
        uppers=(Upper("chair_back", "back", "back_height", "back_tilt"), Upper("chair_arm", "arms", "arm_height")),
        toggles=(("chair_back", "back"), ("chair_arm", "arms"), ("chair_head", "headrest"), ("footrest", "footrest")),
    ),
    Category(
        "table",
        ("tabletop",),
        "top",
        "top_width",
        "top_depth",
        "table_height",
        "top_thickness",
        toggles=(("drawer", "drawers"), ("shelf", "shelves"), ("cabinet_door", "doors"), ("bench", "benches")),
    ),
    Category(
        "bed",
        ("bed_sleep_area",),
        "mattress",
        "bed_width",
        "bed_length",
        "sleep_height",
        "mattress_thickness",
        uppers=(Upper("headboard", "headboard", "headboard_height"),),
        toggles=(("headboard", "headboard"), ("ladder", "ladder")),
    ),
    Category(
        "storage_furniture",
        ("cabinet_frame",),
        "cabinet",
        "cabinet_width",
        "cabinet_depth",
        "cabinet_height",
        "frame_height",
        legs=("leg", "foot"),
        toggles=(("drawer", "drawers"), ("cabinet_door", "doors"), ("mirror", "mirror"), ("countertop", "countertop")),
    ),
    Category(
        "trash_can",
        ("container",),
        "container",
        "can_width",
        "can_depth",
        "can_height",
        "container_height",
        legs=("foot",),
        toggles=(("cover", "lid"),),
    ),
)

BY_ROOT = {c.root: c for c in CATEGORIES}


def category_of(root_label: str) -> Category | None:
    key = root_label.strip().lower().replace(" ", "_")
    return BY_ROOT.get(key)
