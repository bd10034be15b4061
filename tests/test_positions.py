"""Source positions count lines as the lexer does (only \\n ends a line), everywhere a line number
becomes text: the quoted line of a diagnostic, `pcgc fmt`'s comments, the IR reader. PCG008 has a
place; a byte-order mark reads the same through the API as from a file."""

from __future__ import annotations

import pytest

import proc3d
from proc3d.diagnostics import PCGError, Source, source_lines
from proc3d.driver import check_source, compile_program
from proc3d.lang.formatter import format_source
from proc3d.lang.parser import read_source

# Characters str.splitlines breaks at and the lexer does not: where they may stand in PCG text
# (whitespace, a comment, a string), an earlier line holding one must not shift the lines after it.
SPLITLINES_ONLY = ["\r", "\x0b", "\x0c", "\x1c", "\x1d", "\x1e", "\x85", "\u2028", "\u2029"]


def error(text: str, filename: str = "x.pcg") -> PCGError:
    with pytest.raises(PCGError) as err:
        check_source(Source(text, filename))
    return err.value


@pytest.mark.parametrize("ch", SPLITLINES_ONLY, ids=[f"U+{ord(c):04X}" for c in SPLITLINES_ONLY])
@pytest.mark.parametrize("where", ["comment", "string"])
def test_a_diagnostic_after_an_odd_line_break_quotes_its_own_line(ch, where):
    first = f"in a = 1.0  # one{ch}two\n" if where == "comment" else f'in a = 1.0 "one{ch}two"\n'
    err = error(first + "\nout cube(size=b)\n")
    (d,) = err.diagnostics
    assert d.code == "PCG010" and d.span is not None and (d.span.line, d.span.col) == (3, 15)
    shown = err.render().splitlines()
    assert "3 | out cube(size=b)" in shown
    assert shown[shown.index("3 | out cube(size=b)") + 1] == "  |               ^"


def test_a_form_feed_between_tokens_is_whitespace_and_keeps_the_lines():
    err = error("in a = 1.0\x0c\nx =\x0ccube()\x0c  # c\x0c\nout cube(size=b)\n")
    assert [(d.code, d.span and (d.span.line, d.span.col)) for d in err.diagnostics] == [("PCG010", (3, 15))]
    assert "3 | out cube(size=b)" in err.render().splitlines()


def test_an_unexpected_odd_character_is_shown_as_a_space_under_its_caret():
    err = error("in a = 1.0\nx = cube()\x85 \nout x\n")
    (d,) = err.diagnostics
    assert (d.code, d.span and (d.span.line, d.span.col)) == ("PCG002", (2, 11))
    assert "\x85" in d.message or "\\x85" in d.message
    lines = err.render().splitlines()
    assert "2 | x = cube()  " in lines and lines[lines.index("2 | x = cube()  ") + 1] == "  |           ^"
    assert all(c.isprintable() for line in lines for c in line)


def test_crlf_lines_quote_without_the_carriage_return():
    err = error("in a = 1.0\r\n\r\nout cube(size=b)\r\n")
    (d,) = err.diagnostics
    assert d.span is not None and (d.span.line, d.span.col, d.span.end_col) == (3, 15, 16)
    assert "\r" not in err.render() and "3 | out cube(size=b)" in err.render().splitlines()


def test_a_hostile_file_name_cannot_write_to_the_terminal():
    text = error("out cube(size=b)\n", "x\x1b[2J\r\n.pcg").render()
    assert "\x1b" not in text and "\r" not in text and "x\\x1b[2J\\r\\n.pcg:1:15" in text


def test_source_lines_split_only_at_newlines():
    assert source_lines("a\x85b\u2028c\r\nd\re\x0c\n\n") == ["a\x85b\u2028c", "d\re\x0c", ""]
    assert source_lines("") == [""] and source_lines("a") == ["a"] and source_lines("a\n") == ["a"]


@pytest.mark.parametrize("ch", SPLITLINES_ONLY, ids=[f"U+{ord(c):04X}" for c in SPLITLINES_ONLY])
def test_fmt_keeps_comments_in_place_after_an_odd_line_break(ch):
    src = f"# head{ch}still the head\nin a = 1.0  # the slider{ch}x\n\n# above out\nout   cube(size=a)  # last\n"
    assert format_source(src) == (
        f"# head{ch}still the head\nin a = 1.0  # the slider{ch}x\n\n# above out\nout cube(size=a)  # last\n"
    )


def test_a_long_line_is_quoted_around_its_column():
    err = error("out cube(size=1" + " + 1" * 200 + " + b)\n")
    shown = err.render().splitlines()
    assert shown[1] == " --> x.pcg:1:819"  # 15 + 4 * 201
    assert shown[3].startswith("1 | …") and len(shown[3]) < 200 and shown[3].endswith("+ b)")
    assert shown[4].index("^") == shown[3].index("b)")


# ── PCG008: nesting too deep, at the statement it happens in ──────────────────────────────────

DEEP = {
    "parser": "x = " + "join(" * 5000 + "cube()" + ")" * 5000,  # the parse tree's transform recurses
    "lowering": "x = cube()" + " |> T(1, 0, 0)" * 400,  # the lowering of a pipe chain recurses
}


@pytest.mark.parametrize("stage", list(DEEP))
def test_nesting_too_deep_is_reported_at_its_statement(stage):
    err = error(f"in a = 1.0\n\n{DEEP[stage]}\nout cube(size=b)\ny = {DEEP[stage][4:]}\n")
    deep = [d for d in err.diagnostics if d.code == "PCG008"]
    assert [(d.span.line, d.span.col) for d in deep if d.span] == [(3, 1), (5, 1)]  # both, in place
    assert "3 | x = " in err.render() and "--> x.pcg:3:1" in err.render()


def test_a_graph_too_deep_for_an_emitter_is_pcg008_at_the_deepest_expression():
    text = "in a = 1.0 [0, 2]\nb = cube()\nx = a" + " + a" * 420 + "\nout cube(size=x)\n"
    with pytest.raises(PCGError) as err:
        compile_program(Source(text, "x.pcg"), "openscad")  # its expression writer recurses
    (d,) = err.value.diagnostics
    assert d.code == "PCG008" and d.span is not None and d.span.line == 3


# ── the byte-order mark ──────────────────────────────────────────────────────────────────────


def test_the_api_reads_a_byte_order_mark_as_files_do(tmp_path):
    text = "\ufeffin a = 1.0\nout cube(size=b)\n"
    path = tmp_path / "bom.pcg"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(PCGError) as from_api:
        proc3d.check(text, filename=str(path))
    with pytest.raises(PCGError) as from_file:
        check_source(read_source(str(path)))
    assert from_api.value.render() == from_file.value.render()
    assert [(d.code, d.span and d.span.col) for d in from_api.value.diagnostics] == [("PCG010", 15)]
    assert proc3d.check("\ufeffout cube()\n").output.name == "cube"
    assert proc3d.parse("\ufeffout cube()\n").statements
    assert format_source("\ufeffout  cube()\n") == "out cube()\n"


def test_file_level_errors_that_have_a_place_name_it(tmp_path):
    def read_error(data: bytes) -> tuple[int, int] | None:
        path = tmp_path / "f.pcg"
        path.write_bytes(data)
        with pytest.raises(PCGError) as err:
            check_source(read_source(str(path)))
        (d,) = err.value.diagnostics
        return (d.span.line, d.span.col) if d.span else None

    assert read_error(b"in a = 1.0\nout cube()\x00\n") == (2, 11)  # PCG005: the first NUL
    assert read_error(b"\xef\xbb\xbfout cube()  # caf\xe9\n") == (1, 18)  # after a BOM, as the lexer counts
    assert read_error(b"leg = cube()\n") == (1, 13)  # PCG040: where the `out` would go
    assert read_error(b"# nothing\n") == (1, 1)  # PCG007
