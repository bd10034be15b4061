"""What an installed proc3d holds: every data file the package reads at run time is package data.

An editable install (the test command's) reads the checkout, so a file missing from
pyproject.toml's package-data would only fail once the wheel is installed (OpenSCAD's helper
library did)."""

from __future__ import annotations

import tomllib

from conftest import ROOT


def test_every_data_file_is_package_data():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    patterns = config["tool"]["setuptools"]["package-data"]["proc3d"]
    package = ROOT / "proc3d"
    covered = {p for pattern in patterns for p in package.glob(pattern)}
    data = {
        p
        for p in package.rglob("*")
        if p.is_file() and p.suffix not in (".py", ".pyc") and "__pycache__" not in p.parts
    }
    assert sorted(str(p.relative_to(package)) for p in data - covered) == []
