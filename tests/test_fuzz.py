"""Fuzzing: no input, however broken, makes the compiler raise anything but a diagnostic."""

from __future__ import annotations

import pathlib
import random
import sys
from collections.abc import Callable, Iterator, Sequence

import pytest
from conftest import EXAMPLES, ROOT
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from proc3d import PCGError
from proc3d.diagnostics import Source
from proc3d.driver import check_source, compile_program
from proc3d.geometry.evaluate import evaluate
from proc3d.ir.text import parse_program, print_program
from proc3d.lang.formatter import format_source

sys.path.insert(0, str(ROOT / "tools"))

import fuzz
import pcg_mutate

TOKENS = [
    "in ", "out ", "x", "y", "legs", " = ", "=", "(", ")", "[", "]", ",", "|>", "+", "-", "*", "/", "%", "**",
    "<", "==", " and ", " or ", "not ", ".x", ".w", "1", "2.5", "-3", "1e9", "true", "false", '"s"', "@g",
    "cube(", "cylinder(", "T(", "S(", "switch(", "join(", "fill", "instance(", "radius=", "fill=", "\n",
    "#c", " ", "\t", "\\\n", "$", "'", "é", "(1, 2, 3)",
]  # fmt: skip
CORPUS = [p.read_text() for p in EXAMPLES]


def _run(text: str) -> None:
    try:
        prog = check_source(Source(text, "fuzz.pcg"))
    except PCGError as err:
        assert err.diagnostics, "a PCGError always carries a diagnostic"
        assert all(d.code.startswith("PCG") for d in err.diagnostics)
        err.render()
        return
    # Whatever checks must also print, round-trip and format; baking may still refuse (PCG032 at the
    # defaults is only a warning at check time), but only with a diagnostic.
    assert print_program(parse_program(print_program(prog))) == print_program(prog)
    format_source(text)
    try:
        compile_program(Source(text, "fuzz.pcg"), "ir")
    except PCGError as err:
        assert err.codes and "PCG102" in [w.code for w in prog.warnings]
    # The evaluator takes whatever checks: a valid mesh or a diagnostic (the vertex limit), never a crash.
    try:
        mesh = evaluate(prog, vertex_limit=200_000)
    except PCGError as err:
        assert err.codes == ["PCG400"]
    else:
        assert mesh.vertices.shape[1] == 3 and int(mesh.face_sizes.sum()) == len(mesh.corners)
        assert not len(mesh.corners) or int(mesh.corners.max()) < len(mesh.vertices)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.sampled_from(TOKENS), max_size=40).map("".join))
def test_token_soup(text: str):
    _run(text)


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200))
def test_arbitrary_text(text: str):
    _run(text)


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(CORPUS or ["out cube()\n"]), st.data())
def test_mutated_examples(text: str, data: st.DataObject):
    # Delete, duplicate or replace a slice of a real program.
    i = data.draw(st.integers(0, len(text)))
    j = data.draw(st.integers(i, min(len(text), i + 30)))
    how = data.draw(st.sampled_from(["delete", "dup", "replace"]))
    if how == "delete":
        text = text[:i] + text[j:]
    elif how == "dup":
        text = text[:j] + text[i:j] + text[j:]
    else:
        text = text[:i] + data.draw(st.sampled_from(TOKENS)) + text[j:]
    _run(text)


@settings(max_examples=150, deadline=None)
@given(st.binary(max_size=300))
def test_ir_text_parser_on_garbage(blob: bytes):
    text = "pcg-ir 1\n" + blob.decode("utf-8", "replace")
    try:
        parse_program(text)
    except PCGError as err:
        assert err.codes


# ── grammar-aware mutation (tools/pcg_mutate.py), every phase, in isolated workers ────────────
#
# The same mutator and oracles as tools/fuzz.py, bounded: a fixed set of cases and a few hypothesis-
# chosen mutation sequences. Each case runs in a worker process (tools/fuzz.py's Pool) under a 3 GB
# address-space cap, so a blow-up is a MemoryError finding rather than an OOM of the CI machine, and a
# hang is killed. The hang guard (HANG_GUARD seconds, 15x the 2 s budget) is not a timing assertion:
# cases that are merely slow are not reported here; tools/fuzz.py measures time (docs/benchmarks.md).
# The expensive mutations (vertex blow-ups, 400 KB lines, 20,000-line programs) are left to
# tools/fuzz.py and tests/test_hostile_inputs.py, to keep this under a minute on two busy cores.

SEED = 13
CASES = 200
HANG_GUARD = 30.0  # seconds: the pool kills a phase at twice this
# Everything but "slow" (a clock reading): crashes, memory, dead or hung workers, bad diagnostics,
# non-finite or unparseable output, injected code, NaN through the API, Model/STL disagreement.
REPORTED = frozenset(
    {
        "crash",
        "memory",
        "died",
        "timeout",
        "bad-diagnostic",
        "nonfinite-output",
        "unparseable-output",
        "injection",
        "numpy-warning",
        "api-accepts-nonfinite",
        "disagree",
    }
)
# The seeds are the corpus's programs up to 8 KB: the 500-part many_parts.pcg costs seconds per case
# (check, four targets and the Model), which tools/fuzz.py can afford and this test cannot.
VALID, ERROR_SEEDS = ([t for t in seeds if len(t) <= 8000] for seeds in pcg_mutate.load_corpus(ROOT))
LIGHT = {name: 0.0 for name in pcg_mutate.EXPENSIVE}
TARGETS = [p for p in fuzz.phases() if p.startswith("emit:")]


@pytest.fixture(scope="module")
def pool(tmp_path_factory: pytest.TempPathFactory) -> Iterator[fuzz.Pool]:
    workers = fuzz.Pool(1, HANG_GUARD, fuzz.DEFAULT_MEM_LIMIT, tmp_path_factory.mktemp("fuzz-stacks"))
    yield workers
    workers.close()


def _phases(i: int) -> list[str]:
    # check, the IR, two targets in rotation (every target is covered every few cases) and the Model
    # (at the defaults, NaN through the API, and the first parameter at its min and max).
    return ["check", "emit:ir", TARGETS[i % len(TARGETS)], TARGETS[(i * 7 + 3) % len(TARGETS)], "model"]


def _report(done: fuzz.Done, ops: Sequence[str]) -> list[str]:
    found = [f for o in done.outcomes for f in o.findings] + fuzz.cross_checks(done.outcomes)
    text = done.job.text if len(done.job.text) < 1500 else done.job.text[:1500] + "…"
    return [
        f"{f.kind} in {f.phase}: {f.message} [{f.frame}]\n  mutations {list(ops)}, file name {done.job.name!r}:\n{text}"
        for f in found
        if f.kind in REPORTED
    ]


def test_mutated_corpus_through_every_phase(pool: fuzz.Pool):
    mutator = pcg_mutate.Mutator(VALID, ERROR_SEEDS, weights=LIGHT)
    cases = {i: mutator.case(SEED, i) for i in range(CASES)}
    assert len({c.text for c in cases.values()}) > CASES * 0.9, "the mutator should rarely repeat itself"
    jobs = [fuzz.Job(i, c.text, c.name, _phases(i), sweep=1) for i, c in cases.items()]
    problems: list[str] = []
    statuses: dict[str, int] = {}
    for done in pool.map(jobs):
        problems += _report(done, cases[done.job.key].ops)
        for o in done.outcomes:
            kind = "model" if o.phase == "model" else "emit" if o.phase != "check" else "check"
            statuses[f"{kind} {o.status}"] = statuses.get(f"{kind} {o.status}", 0) + 1
    # The run reached the emitters and the Model, not only the parser: most light mutations are
    # diagnostics (about 4 in 5 of these 200, as the corpus has it), so a tenth of the cases must
    # get through to the Model and twice as many emissions to a target.
    assert statuses.get("model ok", 0) >= CASES // 10, statuses
    assert statuses.get("emit ok", 0) >= CASES // 5, statuses
    assert not problems, f"{len(problems)} findings; the first ones:\n\n" + "\n\n".join(problems[:5])


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.integers(0, len(VALID) - 1),
    st.lists(st.sampled_from([m for m in pcg_mutate.MUTATIONS if m not in LIGHT]), min_size=1, max_size=4),
    st.randoms(use_true_random=False),
    st.sampled_from(TARGETS),
)
def test_hypothesis_chosen_mutations(pool: fuzz.Pool, seed: int, ops: list[str], rng: random.Random, target: str):
    cx = pcg_mutate.Context(VALID + ERROR_SEEDS, rng)
    text, done_ops = pcg_mutate.apply(VALID[seed], ops, cx)
    (done,) = pool.map([fuzz.Job(0, text, "fuzz.pcg", ["check", target, "model"], sweep=1)])
    problems = _report(done, done_ops)
    assert not problems, "\n\n".join(problems)


def test_mutator_is_deterministic_and_lossless():
    # Case i of a seed never depends on the other cases (so runs shard and findings reproduce) and
    # the tokenizer gives the text back exactly (so token-level mutation changes only what it means to).
    a = pcg_mutate.Mutator(VALID, ERROR_SEEDS)
    b = pcg_mutate.Mutator(VALID, ERROR_SEEDS)
    assert [a.case(5, i) for i in (3, 1, 2)] == [b.case(5, i) for i in (3, 1, 2)]
    assert a.case(5, 1) != a.case(6, 1)
    for text in VALID + ERROR_SEEDS + ["\ufeffx\u2028= 1\r\n\f#c\x85\nout\tcube( )\n", "\"unterminated\n$'"]:
        assert pcg_mutate.untokenize(pcg_mutate.tokenize(text)) == text


@pytest.mark.parametrize("path", EXAMPLES[:4], ids=lambda p: p.stem)
def test_one_lowering_serves_every_target(path: pathlib.Path) -> None:
    # The fuzzer lowers a case once and compiles every target from it: that must be what
    # compile_program gives for each target alone (a pass that changed its input would differ).
    from proc3d import backends
    from proc3d.driver import compile_lowered, lower_source

    source = Source(path.read_text(), str(path))
    lowered = lower_source(source)

    def output(compile: Callable[[], tuple[object, object]]) -> object:
        try:
            return compile()[1]
        except PCGError as err:  # a target that refuses the program refuses it the same way
            return err.render()

    for target in backends.available():
        alone = output(lambda t=target: compile_program(source, t))
        assert output(lambda t=target: compile_lowered(lowered, t)) == alone, target
