"""What the fuzzer checks beyond "no exception": the diagnostics and the output of every target.

    diagnostic_problems(diags, source)   # a code from the catalogue, a span on the right line, a hint
    output_problems("usd", text)         # parseable, no non-finite number, no injected code

Each problem is (kind, detail): the kind names the class of bug (tools/fuzz.py dedupes on kind,
target and detail), the detail says what was seen, in words without numbers so that one bug is one
entry. The checks read each format with the format's own rules (Python with `ast`, USD with pxr,
glTF's accessors, STL's and PLY's float records), never with a guess at what the emitter meant.
"""

from __future__ import annotations

import ast
import base64
import json
import math
import re
import struct
from collections.abc import Iterable, Sequence

import numpy as np
from pcg_mutate import MARKER

from proc3d.diagnostics import Diagnostic, Source
from proc3d.errors import CODES

Problem = tuple[str, str]  # (kind, detail)
FLOAT32_MAX = float(np.finfo(np.float32).max)

# ── diagnostics ────────────────────────────────────────────────────────────────────────────────


def lexer_lines(text: str) -> list[str]:
    """The source's lines as the lexer counts them: only '\\n' ends a line (pcg.lark's _NL)."""
    return [ln.removesuffix("\r") for ln in text.split("\n")]


def diagnostic_problems(diags: Sequence[Diagnostic], source: Source, *, errors: bool) -> list[Problem]:
    """Problems with a PCGError's diagnostics (errors=True) or a program's warnings (errors=False)."""
    out: list[Problem] = []
    if errors and not any(d.severity == "error" for d in diags):
        out.append(("bad-diagnostic", "a PCGError without an error diagnostic"))
    lines = lexer_lines(source.text)
    for d in diags:
        if d.code not in CODES:
            out.append(("bad-diagnostic", f"code {d.code!r} is not in the catalogue"))
            continue
        if d.severity == "error" and not d.help:
            out.append(("bad-diagnostic", f"{d.code} has no hint"))
        if d.span is None:
            out.append(("bad-diagnostic", f"{d.code} has no line:col"))
            continue
        s = d.span
        if not (1 <= s.line <= len(lines) and s.col >= 1 and (s.end_line, s.end_col) >= (s.line, s.col)):
            out.append(("bad-diagnostic", f"{d.code} points outside the source"))
            continue
        if s.col > len(lines[s.line - 1]) + 1:
            out.append(("bad-diagnostic", f"{d.code} points past the end of its line"))
        if source.line_text(s.line) != lines[s.line - 1]:
            # The diagnostic would quote a different line from the one the lexer counted.
            out.append(("bad-diagnostic", f"{d.code} quotes the wrong source line"))
    return out


# ── outputs ────────────────────────────────────────────────────────────────────────────────────


def output_problems(target: str, out: str | bytes) -> list[Problem]:
    check = _CHECKS.get(target)
    if check is None:
        return []
    try:
        return check(out)
    except (ValueError, KeyError, IndexError, TypeError, struct.error, UnicodeDecodeError) as err:
        return [("unparseable-output", f"{target}: {type(err).__name__} reading the output")]


def _as_text(out: str | bytes) -> str:
    return out if isinstance(out, str) else out.decode("utf-8")


_NONFINITE_WORD = re.compile(r"(?<![\w.])-?(nan|inf|infinity)(?![\w])", re.IGNORECASE)


def _python(out: str | bytes) -> list[Problem]:
    text = _as_text(out)
    try:
        tree = ast.parse(text)
    except SyntaxError as err:
        return [("unparseable-output", f"generated Python does not parse: {err.msg}")]
    found: list[Problem] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and node.id == MARKER:
            found.append(("injection", "a string from the input became Python code"))
        elif isinstance(node, ast.Constant) and isinstance(node.value, float) and not math.isfinite(node.value):
            found.append(("nonfinite-output", "a non-finite float literal in the generated Python"))
        elif isinstance(node, ast.Name) and node.id in ("nan", "inf"):
            found.append(("nonfinite-output", f"the name {node.id} in the generated Python"))
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id == "float"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
            and _NONFINITE_WORD.fullmatch(node.args[0].value.strip())
        ):
            found.append(("nonfinite-output", "float('nan'/'inf') in the generated Python"))
    return found


def _strip(text: str, comment: str, strings: Iterable[str]) -> str:
    """The text without its comments and string literals (so a marker there is data, not code)."""
    for pattern in strings:
        text = re.sub(pattern, '""', text, flags=re.DOTALL)
    return re.sub(comment, "", text, flags=re.DOTALL)


_MARKER_WORD = re.compile(rf"(?<!\w){MARKER}(?!\w)")  # not inside a sanitized name like x_pcg_fuzz_injected_


def _code_checks(target: str, code: str) -> list[Problem]:
    found: list[Problem] = []
    if _MARKER_WORD.search(code):
        found.append(("injection", f"a string from the input became {target} code"))
    if _NONFINITE_WORD.search(code):
        found.append(("nonfinite-output", f"nan or inf in the {target} output"))
    return found


def _openscad(out: str | bytes) -> list[Problem]:
    code = _strip(_as_text(out), r"//[^\n]*|/\*.*?\*/", [r'"(?:[^"\\]|\\.)*"'])
    return _code_checks("OpenSCAD", code)


# USD's float-typed attributes (a double holds 1e300; a float turns it into inf).
_USD_FLOAT_LINE = re.compile(r"\b(float[234]?|half[234]?|point3f|normal3f|vector3f|color3f|texCoord2f)(\[\])?\s")
_NUMBER = re.compile(r"(?<![\w.])-?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


def _usd(out: str | bytes) -> list[Problem]:
    text = _as_text(out)
    found: list[Problem] = []
    from pxr import Sdf, Tf

    layer = Sdf.Layer.CreateAnonymous(".usda")
    try:
        ok = layer.ImportFromString(text)
    except Tf.ErrorException as err:
        found.append(("unparseable-output", "pxr refuses the .usda: " + _pxr_reason(str(err))))
    else:
        if not ok:
            found.append(("unparseable-output", "pxr refuses the .usda"))
    code = _strip(text, r"#[^\n]*", [r'"""(?:[^"\\]|\\.)*?"""', r'"(?:[^"\\\n]|\\.)*"', r"'(?:[^'\\\n]|\\.)*'"])
    found += _code_checks("USD", code.replace("#usda 1.0", ""))
    for line in code.splitlines():
        if _USD_FLOAT_LINE.search(line) and any(_over_float32(m.group()) for m in _NUMBER.finditer(line)):
            found.append(("nonfinite-output", "a USD float attribute holds a value beyond float32"))
            break
    return found


def _pxr_reason(message: str) -> str:
    m = re.search(r": '(?::\d+:\d+: )?([^']*?)(?: at |'|$)", message)
    reason = m.group(1) if m else message.strip().splitlines()[0][:80]
    return re.sub(r"'[^']*'|<[^>]*>|\d+", "…", reason)


def _over_float32(number: str) -> bool:
    try:
        return abs(float(number)) > FLOAT32_MAX
    except ValueError:
        return False


def _ir(out: str | bytes) -> list[Problem]:
    from proc3d.diagnostics import PCGError
    from proc3d.ir.text import parse_program

    text = _as_text(out)
    found: list[Problem] = []
    try:
        parse_program(text)
    except PCGError as err:
        found.append(("unparseable-output", f"the IR target's output does not parse back: {err.codes}"))
    # The second line names the program (the file's stem, unquoted): data, as long as it stays one line.
    lines = text.split("\n")
    body = "\n".join(lines[:1] + lines[2:]) if len(lines) > 1 and lines[1].startswith("program ") else text
    found += _code_checks("IR", _strip(body, r"(?!)", [r'"(?:[^"\\]|\\.)*"']))
    return found


def _finite32(data: bytes, what: str) -> list[Problem]:
    usable = len(data) - len(data) % 4
    values = np.frombuffer(data[:usable], dtype="<f4")
    if not np.isfinite(values).all():
        return [("nonfinite-output", f"a non-finite float in the {what}")]
    return []


def _gltf_json(doc: object, buffers: list[bytes], what: str) -> list[Problem]:
    assert isinstance(doc, dict)
    found: list[Problem] = []
    for acc in doc.get("accessors", []):
        for bound in (*acc.get("min", []), *acc.get("max", [])):
            if not math.isfinite(bound) or abs(bound) > FLOAT32_MAX:
                found.append(("nonfinite-output", f"an accessor bound beyond float32 in the {what}"))
        if acc.get("componentType") != 5126 or "bufferView" not in acc:
            continue
        view = doc["bufferViews"][acc["bufferView"]]
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}.get(acc["type"], 1)
        data = buffers[view["buffer"]][start : start + acc["count"] * width * 4]
        found += _finite32(data, f"{what}'s float accessors")
    return sorted(set(found))


def _nonfinite_constant(name: str) -> object:
    raise ValueError(f"JSON holds {name}")


def _gltf(out: str | bytes) -> list[Problem]:
    try:
        doc = json.loads(_as_text(out), parse_constant=_nonfinite_constant)
    except ValueError as err:
        return [("nonfinite-output" if "JSON holds" in str(err) else "unparseable-output", f".gltf JSON: {err}")]
    buffers = []
    for buf in doc.get("buffers", []):
        uri = buf.get("uri", "")
        buffers.append(base64.b64decode(uri.split(",", 1)[1]) if uri.startswith("data:") else b"")
    return _gltf_json(doc, buffers, ".gltf")


def _glb(out: str | bytes) -> list[Problem]:
    assert isinstance(out, bytes)
    magic, _, length = struct.unpack_from("<4sII", out, 0)
    if magic != b"glTF" or length != len(out):
        return [("unparseable-output", ".glb header does not match the file")]
    pos, chunks = 12, []
    while pos < len(out):
        size, kind = struct.unpack_from("<II", out, pos)
        chunks.append((kind, out[pos + 8 : pos + 8 + size]))
        pos += 8 + size
    try:
        doc = json.loads(chunks[0][1].decode("utf-8"), parse_constant=_nonfinite_constant)
    except ValueError as err:
        return [("nonfinite-output" if "JSON holds" in str(err) else "unparseable-output", f".glb JSON: {err}")]
    return _gltf_json(doc, [chunks[1][1] if len(chunks) > 1 else b""], ".glb")


def _stl(out: str | bytes) -> list[Problem]:
    assert isinstance(out, bytes)
    (count,) = struct.unpack_from("<I", out, 80)
    if len(out) != 84 + 50 * count:
        return [("unparseable-output", "binary STL size does not match its triangle count")]
    records = np.frombuffer(out[84:], dtype=np.dtype([("f", "<f4", (12,)), ("attr", "<u2")]))
    return [] if np.isfinite(records["f"]).all() else [("nonfinite-output", "a non-finite float in the STL")]


def _ply(out: str | bytes) -> list[Problem]:
    assert isinstance(out, bytes)
    end = out.index(b"end_header\n") + len(b"end_header\n")
    header = out[:end].decode("ascii").splitlines()
    m = next((re.match(r"element vertex (\d+)", ln) for ln in header if ln.startswith("element vertex")), None)
    if m is None:
        return [("unparseable-output", "PLY without a vertex element")]
    props = header[header.index(m.group()) + 1 :]
    floats = 0
    for ln in props:
        if not ln.startswith("property float"):
            break
        floats += 1
    return _finite32(out[end : end + int(m.group(1)) * floats * 4], "PLY vertices")


_OBJ_KEYWORDS = frozenset({"v", "vn", "vt", "vp", "f", "l", "p", "o", "g", "s", "usemtl", "mtllib", "#"})


def _obj(out: str | bytes) -> list[Problem]:
    found: set[Problem] = set()
    for line in _as_text(out).splitlines():
        word = line.split(" ", 1)[0]
        if not line.strip() or line.startswith("#"):
            continue
        if word not in _OBJ_KEYWORDS:
            found.add(("unparseable-output", "an OBJ line that is not a statement"))
        elif word in ("v", "vn", "vt") and not all(math.isfinite(float(x)) for x in line.split()[1:]):
            found.add(("nonfinite-output", "a non-finite coordinate in the OBJ"))
    return sorted(found)


_CHECKS = {
    "blender": _python,
    "infinigen": _python,
    "openscad": _openscad,
    "usd": _usd,
    "ir": _ir,
    "gltf": _gltf,
    "glb": _glb,
    "stl": _stl,
    "ply": _ply,
    "obj": _obj,
}
