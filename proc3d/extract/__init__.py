"""Extraction of PCG programs from part hierarchies (PartNet, StructureNet, segmented meshes)."""

from __future__ import annotations

from proc3d.extract.hierarchy import ExtractError, Hierarchy, load
from proc3d.extract.program import Extracted, build

__all__ = ["ExtractError", "Extracted", "Hierarchy", "build", "load"]
