"""The diagnostics corpus: invalid programs in tests/golden/errors/, each run through `pcgc` as a
user would (`pcgc check`, or `pcgc FILE --target T --set …` when the file's header asks for
them with `# target: T` / `# set: NAME=VALUE` lines), with the rendered diagnostics snapshotted.
"""

from __future__ import annotations

import pytest
from conftest import ROOT

from proc3d.cli import main

ERRORS = sorted((ROOT / "tests" / "golden" / "errors").glob("*.pcg"))


def test_the_corpus_is_large_and_varied():
    assert len(ERRORS) >= 40
    assert all(p.read_text().startswith("# ") for p in ERRORS)  # each says what is wrong with it


@pytest.mark.parametrize("path", ERRORS, ids=[p.stem for p in ERRORS])
def test_diagnostic(path, snapshot, capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)  # paths in the messages are relative, the same on every machine
    header = [line[2:].split(":", 1) for line in path.read_text().splitlines() if line.startswith("# ") and ":" in line]
    target = next((v.strip() for k, v in header if k == "target"), None)
    sets = [a for k, v in header if k == "set" for a in ("--set", v.strip())]
    rel = str(path.relative_to(ROOT))
    out = str(tmp_path / "out")
    argv = [rel, "--target", target or "ir", *sets, "-o", out] if target or sets else ["check", rel]
    try:
        code = main(argv)
    except SystemExit as exit_:  # a malformed command line: argparse's usage error
        code = int(exit_.code or 0)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()  # bad input writes nothing
    if not path.stem.startswith("warning_"):
        assert code != 0 and "error[PCG" in err
    else:
        assert code == 0 and "warning[PCG" in err
    assert f"exit {code}\n{err}" == snapshot
