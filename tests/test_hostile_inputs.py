"""Regression cases for every crash, hang and blow-up that issue 13's attack (and tools/fuzz.py) found.

The standard for bad input (issue 13): a coded diagnostic with a span and a hint, no traceback,
bounded work. Where the issue fixes the behaviour, the test asserts it. Where it leaves the code or
the exact behaviour open, the test asserts only the floor: PCGError or success, never another
exception, and no non-finite value (nor a float32 overflow) in any output.

Cases that could hang or exhaust memory run in a subprocess under an address-space cap of 2 GiB
over the interpreter's own (the issue's memory budget) and a hang guard (WATCHDOG seconds, 30×
the 2 s budget: it keeps a regression from stalling CI; it is not a timing assertion). Work bounds
are asserted without a clock: the number of Python calls a check makes must grow linearly.

Status on main at 6d598c0 (before the issue-13 fixes), from running this file: every test FAILS
except test_api_refuses_nonfinite_values[inf, -inf] (the range check catches them),
test_set_refuses_malformed_text[(nan, 0, 0)] and test_vertex_budget_counts_every_node[array,
instance, realize], which pass. How the others fail on main:
  test_fold_never_computes_unbounded_integers     3 ** 2147483648 hangs; 10 ** 400, 2 ** 1024, 9 ** 9 ** 9 check cleanly
  test_nonfinite_constant_is_a_diagnostic         exp(1000), 1e308 * 10, … check cleanly
  test_huge_int_literal_is_a_diagnostic           ValueError (Python's 4,300-digit limit)
  test_every_target_is_safe                       OverflowError/ValueError in the evaluator and OpenSCAD,
                                                  NaN/inf in USD, glTF, STL, …; pxr refuses the USD of
                                                  an int range beyond int32 and of the name clash
  test_api_refuses_nonfinite_values[nan]          NaN passes the range check
  test_set_refuses_malformed_text                 full-width digits, 1e309 with no range, "(1, 2, 3"
  test_derived_input_out_of_range_behaves_…       ValueError, ZeroDivisionError (USD, Model.mesh); USD and
                                                  Model take an array count over its max, STL says PCG032
  test_model_and_baked_target_agree               Model.set(w=0.5) meshes, STL says PCG032
  test_usd_names_are_unique                       two prims named a_1
  test_diagnostics_are_linear                     ×2 input → ×4.0 calls (misspelt), ×3.0 (unused),
                                                  ×3.2 (undefined), ×2.85 (defined twice), ×3.2 (outputs)
  test_vertex_budget_counts_every_node[join…]     join and mirror pass the vertex limit
  test_joined_grids_stay_in_budget                MemoryError under the cap (7.8 GB uncapped)
  test_grid_at_the_limit_stays_in_memory          MemoryError under the cap (6.6 GB uncapped)
  test_line_at_the_file_limit_stays_in_memory     56 s, then PCG008 without line:col
  test_piped_input_has_the_file_limit             the read is cut at the limit: PCG007 "empty"
  test_api_strips_a_bom                           PCG002 on the BOM
  test_diagnostics_quote_the_line_the_lexer_…     the caret line quotes the text after the separator
  test_every_error_has_a_span_and_a_hint          PCG008, PCG007, PCG040 have no line:col; PCG020 no hint
  test_found_by_fuzzing                           each id names the bug: V values, E escaping, O other
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap

import pytest
from conftest import ROOT

sys.path.insert(0, str(ROOT / "tools"))

from fuzz import CaseRun, phases
from fuzz_oracles import lexer_lines, output_problems

import proc3d
from proc3d import backends
from proc3d.diagnostics import PCGError, Source
from proc3d.driver import check_source, compile_program
from proc3d.geometry.evaluate import evaluate
from proc3d.geometry.model import Model
from proc3d.ir.text import print_program
from proc3d.lang.parser import MAX_SOURCE_BYTES

WATCHDOG = 60  # seconds; see the module docstring
MEMORY_BUDGET = 2 * 1024**3  # issue 13: peak memory ≤ 2 GB for any program the default budget admits
BAD = ("crash", "memory", "died", "nonfinite-output", "unparseable-output", "injection")


def assert_diagnosed(err: PCGError, text: str) -> None:
    """A coded diagnostic from the catalogue, with a span on a real line and a hint."""
    assert err.diagnostics, "a PCGError carries a diagnostic"
    lines = lexer_lines(text)
    for d in err.diagnostics:
        if d.severity != "error":
            continue
        assert d.code.startswith("PCG"), d
        assert d.span is not None, f"{d.code} has no line:col"
        assert 1 <= d.span.line <= len(lines), d
        assert d.help, f"{d.code} has no hint"
    rendered = err.render()
    assert "Traceback" not in rendered


def check_diagnosed(text: str) -> PCGError:
    with pytest.raises(PCGError) as info:
        check_source(Source(text, "hostile.pcg"))
    assert_diagnosed(info.value, text)
    return info.value


def assert_safe_everywhere(text: str, name: str = "hostile.pcg") -> None:
    """check, every target and the live Model: PCGError or success, finite output, nothing injected."""
    run = CaseRun(text, name)
    bad = []
    for phase in phases():
        outcome = run.run(phase)
        bad += [f"{phase}: {f.kind}: {f.message} [{f.frame}]" for f in outcome.findings if f.kind in BAD]
    assert not bad, "\n".join(bad)


# ── isolation for cases that hang or blow up on main ───────────────────────────────────────────

_HELPER = textwrap.dedent(
    """
    import json, resource, sys, traceback
    sys.path.insert(0, sys.argv[1])
    sys.path.insert(0, sys.argv[1] + "/tools")
    from fuzz_oracles import output_problems
    from proc3d import backends
    from proc3d.diagnostics import PCGError, Source
    from proc3d.driver import check_source, compile_program, read_source
    from proc3d.geometry.model import Model
    for name in backends.available():
        backends.get(name)  # imported before the cap: the cap is for the program's own work

    def vm(field):
        for line in open("/proc/self/status"):
            if line.startswith(field + ":"):
                return int(line.split()[1]) * 1024
        return 0

    req = json.loads(sys.stdin.read())
    cap = vm("VmSize") + req["budget"]
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
    out = {"status": "ok", "codes": [], "problems": []}
    try:
        source = read_source(req["path"]) if req.get("path") else Source(req["text"], "hostile.pcg")
        if req["op"] == "check":
            check_source(source)
        elif req["op"] == "model":
            Model(check_source(source)).mesh()
        else:
            result = compile_program(source, req["op"])[1]
            out["problems"] = output_problems(req["op"], result)
    except PCGError as err:
        out.update(status="diagnostic", codes=err.codes, rendered=err.render(),
                   spans=[d.span is not None for d in err.diagnostics if d.severity == "error"])
    except BaseException as err:
        out.update(status="exception", error=f"{type(err).__name__}: {str(err)[:300]}",
                   traceback="".join(traceback.format_exception(err)[-6:]))
    out["peak_rss_mb"] = vm("VmHWM") // 2**20
    print(json.dumps(out))
    """
)


def isolated(op: str, text: str | None = None, path: str | None = None) -> dict[str, object]:
    """Run `op` (check, model or a target) in a subprocess under the memory cap and the hang guard."""
    request = json.dumps({"op": op, "text": text, "path": path, "budget": MEMORY_BUDGET})
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _HELPER, str(ROOT)],
            input=request,
            capture_output=True,
            text=True,
            timeout=WATCHDOG,
        )
    except subprocess.TimeoutExpired:
        return {"status": "hung", "error": f"no answer in {WATCHDOG} s"}
    if proc.returncode != 0 or not proc.stdout.strip():
        return {"status": "died", "error": f"exit {proc.returncode}: {proc.stderr[-1500:]}"}
    result: dict[str, object] = json.loads(proc.stdout.strip().splitlines()[-1])
    return result


def assert_isolated_ok_or_diagnosed(result: dict[str, object]) -> None:
    assert result["status"] in ("ok", "diagnostic"), f"{result.get('error')}\n{result.get('traceback', '')}"
    assert result.get("problems") in (None, []), result["problems"]
    assert all(result.get("spans", [])), f"an error without line:col: {result.get('rendered')}"


# ── values: checked where they enter and where they are derived (issue 13, item 3) ─────────────


@pytest.mark.parametrize(
    "expr",
    ["3 ** 2147483648", "10 ** 400", "2 ** 1024", "9 ** 9 ** 9"],
)
def test_fold_never_computes_unbounded_integers(expr):
    # Folding `3 ** 2147483648` computed a billion-digit integer: `pcgc check` hung. As a size the
    # value is infinite, so the program is refused with the span of the node that made it.
    result = isolated("check", f"out cube(size={expr})\n")
    assert result["status"] == "diagnostic", result
    assert all(result["spans"]), result["rendered"]


@pytest.mark.parametrize(
    "expr",
    ["exp(1000)", "1e308 * 10", "-1e308 - 1e308", "sin(1e308 * 10)", "int(1e308 * 10)", "0 / 0 + exp(710)"],
)
def test_nonfinite_constant_is_a_diagnostic(expr):
    # "A non-finite result is a diagnostic with the span of the node that made it."
    text = f"out cube(size={expr})\n"
    err = check_diagnosed(text)
    assert any(d.span is not None and d.span.line == 1 and d.span.col >= 15 for d in err.diagnostics)


def test_huge_int_literal_is_a_diagnostic():
    # A literal over Python's 4,300-digit conversion limit was a ValueError from int().
    text = "out cube(size=1" + "0" * 5000 + ")\n"
    err = check_diagnosed(text)
    span = err.diagnostics[0].span
    assert span is not None and (span.line, span.col) == (1, 15)


@pytest.mark.parametrize(
    "text",
    [
        pytest.param("out cube(size=exp(1000))\n", id="exp-1000"),
        pytest.param("in a = 2 [1, 3]\nout cube(size=a ** 400)\n", id="param-pow-400"),
        pytest.param("in a = 1.0 [0, 2]\nout cube(size=sin(a * 1e308 * 10))\n", id="trig-of-inf"),
        pytest.param("in a = 1.0 [1, 2]\nout cylinder(vertices=int(a * 1e308 * 10))\n", id="int-of-inf"),
        pytest.param("out cube(size=1e38 * 10)\n", id="float32-overflow"),
        pytest.param("in a = 1.0 [0, 2]\nout cube(size=a * 1e38 * 10)\n", id="param-float32-overflow"),
        pytest.param("in a = 1.0 [-1e308, 1e308]\nout cube(size=a)\n", id="openscad-range-1e308"),
        pytest.param("in a = 1 [-2147483649, 2147483648]\nout cube(size=a)\n", id="int-range-beyond-int32"),
        pytest.param("in a = 1.0\nout cube(size=(a, a * 1e308, 1))\n", id="vector-overflow"),
        pytest.param("in n = 5 [3, 10]\nout cylinder(vertices=n - 10)\n", id="derived-below-min"),
        pytest.param("a = cube()\na_1 = cube(size=2)\nout join(a, a, a_1)\n", id="usd-name-clash"),
    ],
)
def test_every_target_is_safe(text):
    assert_safe_everywhere(text)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
def test_api_refuses_nonfinite_values(bad):
    # "In the API, NaN passes range checks."
    text = "in a = 1.0 [0, 2]\nout cube(size=a)\n"
    with pytest.raises(PCGError) as info:
        proc3d.compile(text, "stl", params={"a": bad})
    assert info.value.codes and all(c.startswith("PCG05") for c in info.value.codes)
    model = Model(check_source(Source(text)))
    with pytest.raises(PCGError):
        model.set(a=bad)
    assert model.values["a"] == 1.0


@pytest.mark.parametrize(
    ("decl", "value"),
    [
        ("in a = 1.0", "１.５"),  # full-width digits
        ("in a = 1.0", "1e309"),  # infinity, with no range to catch it
        ("in a = 1", "１"),
        ("in v = (1.0, 1.0, 1.0)", "(1, 2, 3"),  # unbalanced parentheses
        ("in v = (1.0, 1.0, 1.0)", "1, 2, 3))"),
        ("in v = (1.0, 1.0, 1.0)", "(nan, 0, 0)"),
    ],
)
def test_set_refuses_malformed_text(decl, value):
    text = f"{decl}\nout cube(size={decl.split()[1]})\n"
    name = decl.split()[1]
    with pytest.raises(PCGError) as info:
        compile_program(Source(text, "s.pcg"), "ir", params={name: value})
    assert info.value.codes == ["PCG051"], info.value.render()


@pytest.mark.parametrize(
    "text",
    [
        pytest.param("in n = 5 [3, 10]\nout cylinder(vertices=n - 10)\n", id="cylinder-vertices"),
        # Found by tools/fuzz.py: the same for uv_sphere, for int() of a parameter, and above a max
        # (USD wrote all 100,010 copies; with + 1000000 it took 1.6 GB and over 4 s).
        pytest.param("in n = 5 [3, 10]\nout uv_sphere(segments=n - 10)\n", id="uv-sphere-segments"),
        pytest.param("in d = 0.4 [0.3, 0.5]\nout cone(vertices=int(d))\n", id="int-of-parameter"),
        pytest.param("in n = 10 [1, 20]\nout array(cube(), n + 100000, (1, 0, 0))\n", id="array-over-max"),
    ],
)
def test_derived_input_out_of_range_behaves_the_same_everywhere(text):
    # `vertices=n - 10` is -5 at the default: USD and Model.mesh() raised ValueError, the mesh
    # targets said PCG032. The issue asks for one behaviour (Blender's: empty geometry with a node
    # warning) in the evaluator, the Model and every baked target. Until the code is settled this
    # asserts the part that does not depend on it: nothing raises, and all of them agree.
    verdicts = {}
    for target in backends.available():
        try:
            compile_program(Source(text, "d.pcg"), target)
            verdicts[target] = "ok"
        except PCGError as err:
            assert_diagnosed(err, text)
            verdicts[target] = "refused"
    try:
        Model(check_source(Source(text, "d.pcg"))).mesh()
        verdicts["Model.mesh"] = "ok"
    except PCGError as err:
        assert_diagnosed(err, text)
        verdicts["Model.mesh"] = "refused"
    # The evaluating ones: `ir` is baked but only prints the IR, so the evaluator's vertex budget
    # (which an array past its max can exceed) does not apply to it, as to blender or openscad.
    baked = {
        k: v
        for k, v in verdicts.items()
        if k == "Model.mesh" or (k != "ir" and backends.get(k).baked)  # type: ignore[union-attr]
    }
    assert len(set(baked.values())) == 1, baked


def test_model_and_baked_target_agree():
    # "Model.set(w=0.5) returns a mesh where the STL target refuses the same value with PCG032."
    text = "in w = 1.0 [0, 2]\nout cylinder(radius=w - 0.6)\n"
    model = Model(check_source(Source(text, "w.pcg")))
    model.set(w=0.5)
    try:
        model.mesh()
        live = "ok"
    except PCGError:
        live = "refused"
    try:
        compile_program(Source(text, "w.pcg"), "stl", params={"w": 0.5})
        baked = "ok"
    except PCGError:
        baked = "refused"
    assert live == baked


def test_usd_names_are_unique():
    # Two prims were named a_1 (the renamed second `a` and the user's `a_1`); pxr refused the file.
    text = "a = cube()\na_1 = cube(size=2)\nout join(a, a, a_1)\n"
    out = compile_program(Source(text, "clash.pcg"), "usd")[1]
    assert output_problems("usd", out) == []


# ── budgets: bounded work and memory (issue 13, item 4) ────────────────────────────────────────


def _python_calls(text: str) -> int:
    """How many Python and C functions `check` calls on `text`: work, counted without a clock."""
    calls = 0

    def count(frame: object, event: str, arg: object) -> None:
        nonlocal calls
        if event in ("call", "c_call"):
            calls += 1

    sys.setprofile(count)
    try:
        check_source(Source(text, "many.pcg"))
    except PCGError:
        pass
    finally:
        sys.setprofile(None)
    return calls


def _misspelt(n: int) -> str:
    # Every name is misspelt where it is used: n did-you-mean lookups against n names.
    defs = "".join(f"name_{i} = cube()\n" for i in range(n))
    return defs + "out join(" + ", ".join(f"nmae_{i}" for i in range(n)) + ")\n"


def _unused(n: int) -> str:
    return "".join(f"unused_{i} = {i}\n" for i in range(n)) + "out cube()\n"


def _undefined(n: int) -> str:
    # Found by tools/fuzz.py: n unknown names, each looked up against the n names defined so far.
    return "".join(f"q_{i} = undefined_{i} + 1\n" for i in range(n)) + "out cube()\n"


def _defined_twice(n: int) -> str:
    return "x = 1\n" * n + "out cube()\n"  # found by tools/fuzz.py (PCG014 n times)


def _outputs(n: int) -> str:
    return "out cube()\n" * n  # found by tools/fuzz.py: 20,000 of these took 4 minutes to check


@pytest.mark.parametrize(
    ("make", "n"),
    [(_misspelt, 100), (_unused, 1000), (_undefined, 250), (_defined_twice, 250), (_outputs, 1000)],
    ids=["misspelt-names", "unused-lines", "undefined-names", "defined-twice", "many-outputs"],
)
def test_diagnostics_are_linear(make, n):
    # 3,000 misspelt names took over 120 s and 20,000 unused lines 60 s: quadratic. Doubling the
    # input must about double the work (a linear pass gives 2.0, a quadratic one 4.0).
    small, large = _python_calls(make(n)), _python_calls(make(2 * n))
    assert large / small < 2.5, f"{n} → {small:,} calls, {2 * n} → {large:,} calls"


GRID = "grid(1, 1, 30, 30)"  # 900 vertices: under a limit of 1,000 on its own


@pytest.mark.parametrize(
    "expr",
    [
        pytest.param(f"join({GRID}, {GRID})", id="join"),
        pytest.param(f"mirror({GRID} |> T(1, 0, 0))", id="mirror"),
        pytest.param(f"array({GRID}, 3, (1, 0, 0))", id="array"),
        pytest.param(f"instance({GRID}, {GRID})", id="instance"),
        pytest.param(f"realize(instance({GRID}, {GRID}))", id="realize"),
        pytest.param(f"join(switch(true, {GRID}), {GRID} |> T(2, 0, 0))", id="join-of-switch"),
    ],
)
def test_vertex_budget_counts_every_node(expr):
    # "The vertex and face budget counts the output of every node … before anything is allocated."
    program = check_source(Source(f"out {expr}\n", "budget.pcg"))
    with pytest.raises(PCGError) as info:
        evaluate(program, vertex_limit=1000)
    assert info.value.codes == ["PCG400"]
    model = Model(program, vertex_limit=1000)
    with pytest.raises(PCGError):
        model.mesh()


def test_joined_grids_stay_in_budget():
    # Twelve grids, each under the default limit, joined: 7.8 GB and a traceback.
    grids = ", ".join(["grid(1, 1, 2999, 2999)"] * 12)
    result = isolated("stl", f"out join({grids})\n")
    assert result["status"] == "diagnostic" and result["codes"] == ["PCG400"], result


def test_grid_at_the_limit_stays_in_memory():
    # A 9 M-vertex grid is under the default limit and took 6.6 GB on its way to STL.
    result = isolated("stl", "out grid(1, 1, 3000, 3000)\n")
    assert_isolated_ok_or_diagnosed(result)


def test_line_at_the_file_limit_stays_in_memory(tmp_path):
    # A 4 MiB single line took 27 s and 1.8 GB. Whatever the file limit becomes, a file just under
    # it is checked within the memory budget (the 2 s is tools/fuzz.py's to measure).
    body = "x = " + "1 + " * ((MAX_SOURCE_BYTES - 64) // 4) + "1\nout cube(size=x)\n"
    path = tmp_path / "long.pcg"
    path.write_text(body)
    assert path.stat().st_size <= MAX_SOURCE_BYTES
    assert_isolated_ok_or_diagnosed(isolated("check", path=str(path)))


def test_piped_input_has_the_file_limit(tmp_path):
    # "Piped input skips the 4 MiB limit and is silently cut": a pipe has no size to check first.
    text = "# " + "x" * MAX_SOURCE_BYTES + "\nout cube()\n"
    proc = subprocess.run(
        [sys.executable, "-m", "proc3d.cli", "check", "/dev/stdin"],
        input=text,
        capture_output=True,
        text=True,
        timeout=WATCHDOG,
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert proc.returncode != 0
    assert "PCG006" in proc.stderr and "Traceback" not in proc.stderr


# ── source positions (issue 13, item 7) ────────────────────────────────────────────────────────


def test_api_strips_a_bom():
    # Files are read without their BOM; proc3d.check refused it with PCG002.
    assert print_program(proc3d.check("\ufeffout cube()\n")) == print_program(proc3d.check("out cube()\n"))


@pytest.mark.parametrize("sep", ["\f", "\x85", "\u2028", "\u2029", "\v", "\x1c"], ids=repr)
def test_diagnostics_quote_the_line_the_lexer_counted(sep):
    # The lexer ends lines only at \n; Source.line_text split at every Unicode line break, so an
    # error after a comment holding one of these quoted the wrong line.
    text = f"# note{sep}more\nout cube(size=nope)\n"
    err = check_diagnosed(text)
    d = err.diagnostics[0]
    assert d.span is not None and d.span.line == 2
    assert "2 | out cube(size=nope)" in err.render()


@pytest.mark.parametrize(
    "text",
    [
        pytest.param("out cube(size=" + "(" * 3000 + "1" + ")" * 3000 + ")\n", id="PCG008-nesting"),
        pytest.param("\n", id="PCG007-empty"),
        pytest.param("leg = cube()\n", id="PCG040-no-output"),
        pytest.param("legs_on = true\nout cube(legs_on)\n", id="PCG020-bool-as-size"),
    ],
)
def test_every_error_has_a_span_and_a_hint(text):
    # "Every diagnostic, PCG008 included, has line:col"; the standard for bad input adds a hint.
    check_diagnosed(text)


# ── found by tools/fuzz.py: the minimal input of each distinct finding of the seed-1 run ──────────

N400 = "1" + "0" * 400  # over float's range, under Python's 4,300-digit limit
FOUND_BY_FUZZING: list[tuple[str, str, str]] = [  # (id, program, file name)
    ("V1-pow-1024", "out cube() |> T(2 ** 1024)\n", "f.pcg"),
    ("V3-floor-inf", "out cube() |> T(floor(1e308 * 10))\n", "f.pcg"),
    ("V3-ceil-inf", "out cube() |> T(ceil(1e308 * 10))\n", "f.pcg"),
    ("V3-round-inf", "out cube() |> T(round(1e308 * 10))\n", "f.pcg"),
    ("V3-trunc-inf", "out cube() |> T(trunc(1e308 * 10))\n", "f.pcg"),
    ("V3-fract-1e308", "out cube() |> T(fract(1e308))\n", "f.pcg"),
    ("V3-int-inf-openscad", "out cube() |> T(int(1e308 * 10))\n", "f.pcg"),
    ("V3-negative-base-pow-inf", "out cube() |> T((-8) ** (1e308 * 10 / 3))\n", "f.pcg"),
    ("V4-zero-pow-minus-one", "out cylinder(radius=0.0 ** -1)\n", "f.pcg"),
    ("V4-radius-inf", "out cylinder(radius=1e308 * 10)\n", "f.pcg"),
    ("V4-size-1e308", "out cube(size=1e308)\n", "f.pcg"),
    ("V4-rotation-beyond-float32", "out cube() |> R(3.4028236e38)\n", "f.pcg"),
    ("V5-inf-range-bound", "in r = 0.08 [0.04, 1e999]\nout cube(size=r)\n", "f.pcg"),
    ("V5-negated-inf-literal", "out cube() |> T(-1e309)\n", "f.pcg"),
    ("V5-denormal-range-openscad", "in radius = 0.0 [0, 5e-324]\nout cube(size=radius)\n", "f.pcg"),
    ("V6-400-digit-literal", f"x = {N400}\nout cube(size=x)\n", "f.pcg"),
    ("V6-400-digit-range", f"in p = 0.0 [0, {N400}]\nout cube(size=p)\n", "f.pcg"),
    ("V7-range-to-1e308", "in h = 0.08 [0.02, 1e308]\nout cube(size=(1, 1, h)) |> T(0, 0, h)\n", "f.pcg"),
    ("V7-rotate-by-3.5e38", "in w = 8.0 [0, 3.5e38]\nout torus() |> R(w)\n", "f.pcg"),
    ("V7-rotate-by-inf", "in n = 2 [1, 9]\nout cube() |> R(n * 1e308)\n", "f.pcg"),
    ("V7-tower-power", "in c = 0 [0, 5]\nout cube(size=c ** c ** c)\n", "f.pcg"),
    ("O3-parameter-named-self", "in self = 0.01 [0, 1]\nout cube(size=self)\n", "f.pcg"),
    ("E1-name-becomes-python", "out cube()\n", "a\npcg_fuzz_injected()\n#.pcg"),
    ("E1-name-breaks-python", "out cube()\n", "a\npcg_fuzz_injected()\n.pcg"),
    ("E1-name-triple-quotes", "out cube()\n", '"""\npcg_fuzz_injected()\n""".pcg'),
    ("E1-name-braces", "out cube()\n", "}\ndef Xform pcg_fuzz_injected {\n.pcg"),
    ("E1-name-nul", "out cube()\n", "nul\x00byte.pcg"),
    # The ≥ 100,000-case run on the fixed code (seed 1, case 25,620): a USD variant set writes the
    # branch the defaults do not take, whose power overflowed; the writer unpacked the poison value.
    (
        "U1-usd-variant-overflows",
        "in s = 8.0 [0, 15]\nin on = false\nout join(cube(), switch(on, cube(size=(1, 1, s ** s ** s))))\n",
        "f.pcg",
    ),
]


@pytest.mark.parametrize(("text", "name"), [pytest.param(t, n, id=i) for i, t, n in FOUND_BY_FUZZING])
def test_found_by_fuzzing(text, name):
    assert_safe_everywhere(text, name)
