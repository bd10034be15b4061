"""Shared helpers for the test suite."""

from __future__ import annotations

import pathlib

import pytest

from proc3d.diagnostics import PCGError, Source
from proc3d.driver import check_source, lower_source
from proc3d.ir.core import Program

ROOT = pathlib.Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "examples").glob("*.pcg"))


def check(text: str) -> Program:
    return check_source(Source(text, "test.pcg"))


def lower(text: str) -> Program:
    return lower_source(Source(text, "test.pcg"))


def codes(text: str) -> list[str]:
    """The diagnostic codes a program raises (errors), or its warnings if it compiles."""
    try:
        return [w.code for w in check(text).warnings]
    except PCGError as err:
        return err.codes


@pytest.fixture(params=EXAMPLES, ids=[p.stem for p in EXAMPLES])
def example(request: pytest.FixtureRequest) -> pathlib.Path:
    path: pathlib.Path = request.param
    return path
