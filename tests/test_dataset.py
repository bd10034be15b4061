"""`pcgc dataset build`: the stages, the store, the engines and every bad input, run for real:
Blender renders, a real local Ray (`ray.init(num_cpus=2)`), and a loopback server for the vision
and text endpoints whose answers are fixed (tests/fake_endpoint.py), since no vision model can be
had offline.
"""

from __future__ import annotations

import contextlib
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time
from typing import ClassVar

import pytest
from conftest import default_signals
from fake_endpoint import Server

from proc3d.cli import main
from proc3d.dataset import describe, sample, split
from proc3d.dataset.dedupe import duplicates
from proc3d.dataset.sources import find as find_sources
from proc3d.dataset.stages import validate_unit
from proc3d.diagnostics import Source
from proc3d.driver import check_source
from proc3d.extract import furniture

ROOT = pathlib.Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden"
CHAIR = ROOT / "tests" / "data" / "structurenet" / "example_boxshape.json"
OUTPUTS = ("train.jsonl", "test.jsonl", "pairs.jsonl", "failures.jsonl", "duplicates.jsonl", "card.json", "card.md")
ENV_NAMES = ("PCGC_LLM_BASE_URL", "PCGC_LLM_MODEL", "PCGC_LLM_GRAMMAR", "PCGC_LLM_API_KEY", "PCGC_LLM_TIMEOUT")


@pytest.fixture(autouse=True)
def _no_endpoint_from_env(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ENV_NAMES:
        monkeypatch.delenv(name, raising=False)


def build(*args: str) -> int:
    return main(["dataset", "build", *args])


def rows(path: pathlib.Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def files(out: pathlib.Path) -> dict[str, bytes]:
    """Every output file and every cached result, by path below OUT."""
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


def summary_row(err: str, stage: str) -> list[str]:
    """done, cached, dropped, failed of a stage, from the summary table (not its progress bar)."""
    import re

    line = next(line for line in err.replace("\r", "\n").splitlines() if re.match(rf"{stage}\s+\d", line))
    return line.split()[1:5]


def furniture_source(folder: pathlib.Path, per_category: int = 5) -> pathlib.Path:
    folder.mkdir(parents=True, exist_ok=True)
    for cat in ("Chair", "Table"):
        for seed in range(per_category):
            (folder / f"{cat.lower()}_{seed}.json").write_text(json.dumps(furniture.generate(cat, seed)))
    return folder


# -- the parts ----------------------------------------------------------------------------------


def test_split_is_stratified_by_category_keeps_shapes_together_and_is_deterministic():
    shapes = {f"chair_{i}": "chair" for i in range(20)} | {f"table_{i}": "table" for i in range(10)}
    shapes |= {f"one_off_{i}": f"thing_{i}" for i in range(30)}  # 30 categories of one shape each
    sides = split.split(shapes, 0.1)
    assert sides == split.split(dict(reversed(list(shapes.items()))), 0.1)  # order of the input does not count
    assert sum(sides[s] == "test" for s in shapes if s.startswith("chair")) == 2
    assert sum(sides[s] == "test" for s in shapes if s.startswith("table")) == 1
    assert sum(sides[s] == "test" for s in shapes if s.startswith("one_off")) == 3  # pooled: a tenth of them
    assert split.split({"lamp": "lamp"}, 0.1) == {"lamp": "train"}  # never all of a stratum
    assert sorted(split.split({"a": "x", "b": "x"}, 0.5).values()) == ["test", "train"]
    assert split.split(shapes, 0.1, seed=1) != sides
    assert all(v == "train" for v in split.split(shapes, 0.0).values())


def test_sampled_settings_start_at_the_defaults_stay_in_range_and_repeat():
    text = (GOLDEN / "armchair.pcg").read_text()
    params = list(check_source(Source(text, "armchair.pcg")).params)
    draws = sample.settings(params, text, 6)
    assert draws[0] == {} and len(draws) == 6
    assert draws == sample.settings(params, text, 6)
    assert draws != sample.settings(params, text, 6, seed=1)
    by_name = {p.name: p for p in params}
    changed = 0
    for d in draws[1:]:
        for name, v in d.items():
            p = by_name[name]
            if isinstance(v, float):
                assert p.min <= v <= p.max and len(repr(v)) <= 6  # rounded to a hundredth of the range
                changed += 1
    assert changed >= 5 * 6


def test_duplicates_exact_after_formatting_and_near_by_chamfer_within_one_structure():
    base = "in w = 1.0 [0.5, 2]\nout cube(size=(w, 1, 1))\n"
    spaced = "in w = 1.0 [0.5, 2]\nout cube(size = (w, 1, 1))\n"  # the same program after pcgc fmt
    hair = "in w = 1.0001 [0.5, 2]\nout cube(size=(w, 1, 1))\n"  # moved by 0.1 mm
    wider = "in w = 1.5 [0.5, 2]\nout cube(size=(w, 1, 1))\n"
    other = "out cylinder(radius=0.5, depth=1)\n"  # another structure, kept whatever it looks like
    checked = validate_unit([(f"p{i}.pcg", t) for i, t in enumerate((base, spaced, hair, wider, other))])
    ids = ["a", "b", "c", "d", "e"]
    dups = duplicates(zip(ids, checked, strict=True))
    assert dups == {"b": ("a", "exact"), "c": ("a", "near")}
    assert duplicates(zip(ids, checked, strict=True), near=0.0) == {"b": ("a", "exact")}


def test_describer_and_templates_write_three_levels_from_labels_and_settings():
    [v] = validate_unit([("armchair.pcg", (GOLDEN / "armchair.pcg").read_text())])
    f, size = v["facts"], v["size"]
    assert f["category"] == "armchair" and f["parts"] == ["body", "arms", "back", "legs"]
    assert (
        describe.describe(f, size)
        == "An armchair made of body, arms, back and legs, 0.85 m wide, 0.8 m deep and 0.85 m tall."
    )
    short, medium, long = (describe.template(lv, f, size) for lv in describe.LEVELS)
    assert short == "An armchair with body and arms."
    assert medium.startswith("An armchair with body, arms, back and legs, about 0.85 m wide")
    assert "seat height 0.42" in long and "arms on" in long and len(long) > len(medium) > len(short)


@pytest.mark.parametrize(
    ("reply", "kept"),
    [("  A chair.  ", "A chair."), ('"Request: a tall stool"', "a tall stool"), ("", None), ("   ", None),
     ("\x00\x01 ###", None), ("1234 5678", None), ("<html>oops</html>", None), ("```pcg\nout cube()\n```", None)],
)  # fmt: skip
def test_a_reply_that_is_empty_or_not_text_is_refused(reply, kept):
    assert describe.clean_reply(reply) == kept


# -- the pipeline, offline (describer and templates, no render) -------------------------------


def test_offline_build_writes_chat_and_plain_pairs_a_card_and_resumes_from_the_store(tmp_path, capsys):
    src = furniture_source(tmp_path / "src")
    shutil.copy(GOLDEN / "armchair.pcg", src / "armchair.pcg")
    out = tmp_path / "out"
    assert build(str(src), "--out", str(out), "--no-render", "-j", "1") == 0
    first = capsys.readouterr().err
    pairs = rows(out / "pairs.jsonl")
    items = {p["item"] for p in pairs}
    assert len(items) == 10 + 4  # ten extracted shapes, and the armchair at 4 settings
    assert len(pairs) == 3 * len(items) and {p["level"] for p in pairs} == {"short", "medium", "long"}
    assert [p["id"] for p in pairs] == sorted(p["id"] for p in pairs)
    by_shape: dict[str, set[str]] = {}
    for p in pairs:
        by_shape.setdefault(p["shape"], set()).add(p["split"])
        assert p["caption_source"] == "describer" and p["instruction_source"] == "template"
    assert all(len(s) == 1 for s in by_shape.values())  # a shape's settings and levels stay on one side
    assert {p["category"] for p in pairs} == {"chair", "table", "armchair"}
    assert {p["shape"] for p in pairs if p["split"] == "test"} and {p["split"] for p in pairs} == {"train", "test"}
    chat = rows(out / "train.jsonl") + rows(out / "test.jsonl")
    assert len(chat) == len(pairs)
    roles = {tuple(m["role"] for m in r["messages"]) for r in chat}
    assert roles == {("system", "user", "assistant")}
    program = {p["id"]: p["program"] for p in pairs}
    assert all(r["messages"][2]["content"] == program[r["id"]] for r in chat)
    for r in chat[:5]:  # every assistant answer is a program that compiles
        check_source(Source(r["messages"][2]["content"], "x.pcg"))
    card = json.loads((out / "card.json").read_text())
    assert card["counts"]["pairs"] == {"train": len(rows(out / "train.jsonl")), "test": len(rows(out / "test.jsonl"))}
    assert set(card["counts"]["categories"]) == {"chair", "table", "armchair"}
    assert card["counts"]["levels"]["long"]["train"] + card["counts"]["levels"]["long"]["test"] == len(items)
    md = (out / "card.md").read_text()
    assert "deterministic part-label describer (no vision model was used)" in md
    assert "templated from the part labels and parameter values (no text model was used)" in md
    assert "validate" in first and "cached" in first  # the summary table

    before = files(out)
    assert build(str(src), "--out", str(out), "--no-render", "-j", "2") == 0
    again = capsys.readouterr().err
    assert files(out) == before  # a rerun changes nothing
    assert summary_row(again, "source")[:2] == ["0", "11"]  # nothing done, all eleven sources cached

    # One changed source: only it is computed again.
    (src / "chair_0.json").write_text(json.dumps(furniture.generate("Chair", 99)))
    assert build(str(src), "--out", str(out), "--no-render", "-j", "1") == 0
    third = capsys.readouterr().err
    assert summary_row(third, "source")[:2] == ["1", "10"] and summary_row(third, "validate")[:2] == ["1", "13"]


def test_hostile_sources_are_recorded_and_the_batch_goes_on(tmp_path, capsys):
    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(GOLDEN / "bar_stool.pcg", src / "bar_stool.pcg")
    (src / "garbage.json").write_bytes(os.urandom(64) + b"\xff\xfe")
    (src / "latin1.pcg").write_bytes("# caf\xe9\nout cube()\n".encode("latin-1"))
    (src / "broken.pcg").write_text("in h = 1.0\nout cylinder(depth=h\n")
    (src / "empty.pcg").write_text("out cube(size=(0, 0, 0))\n")
    (src / "deep.json").write_text('{"label": "chair", "children": ' * 3000 + "[]" + "}" * 3000)
    (src / "nolabel.json").write_text('{"children": [{"box": [0,0,0,1,1,1,1,0,0,0,1,0]}]}')
    out = tmp_path / "out"
    assert build(str(src), "--out", str(out), "--no-render", "--samples", "1") == 1
    err = capsys.readouterr().err
    failures = {f["item"]: f for f in rows(out / "failures.jsonl")}
    assert set(failures) == {"garbage", "latin1", "broken", "empty@0", "deep", "nolabel"}
    assert failures["broken"]["reason"].startswith("PCG001") and "(line 2:" in failures["broken"]["reason"]
    assert "UnicodeDecodeError" in failures["latin1"]["reason"]
    assert failures["empty@0"]["stage"] == "validate"
    assert "Traceback" not in err and "bar_stool@0" in {p["item"] for p in rows(out / "pairs.jsonl")}
    assert not [p for p in out.rglob("*") if ".tmp" in p.name or p.name.startswith(".pcgc-")]  # nothing partial


def test_dry_run_counts_items_calls_and_tokens_and_computes_nothing(tmp_path, capsys):
    src = furniture_source(tmp_path / "src", 2)
    out = tmp_path / "out"
    argv = [
        str(src),
        "--out",
        str(out),
        "--samples",
        "3",
        "--caption-model",
        "llava",
        "--base-url",
        "http://127.0.0.1:9/v1",
    ]
    assert build(*argv, "--model", "llama-3", "--dry-run") == 0
    table = capsys.readouterr().out
    lines = {line.split()[0]: line.split() for line in table.splitlines()[1:]}
    assert lines["source"][1] == "4" and lines["validate"][1] == "12" and lines["render"][1] == "12"
    assert lines["caption"][3] == "12" and lines["instruct"][1] == "36" and lines["instruct"][3] == "36"
    assert int(lines["caption"][-1].replace(",", "")) > 12 * 576  # an image is hundreds of tokens
    assert not out.exists()  # nothing was spent, nothing written


def test_the_old_dataset_form_still_works_with_a_deprecation_notice(tmp_path, capsys):
    out = tmp_path / "pairs.jsonl"
    assert main(["dataset", str(GOLDEN / "armchair.pcg"), "-o", str(out)]) == 0
    assert "deprecated: use pcgc dataset build" in capsys.readouterr().err
    assert rows(out)[0]["instruction_source"] == "labels"


@pytest.mark.parametrize(
    ("flags", "message"),
    [(["--views", "0"], "--views must be 1 to 16"), (["--test", "0.9"], "--test must be between 0 and 0.5"),
     (["--caption-model", "llava", "--no-render", "--base-url", "http://x/v1"], "needs the renders"),
     (["--caption-model", "llava"], "needs an endpoint"), (["--address", "auto"], "--address is for --engine ray")],
)  # fmt: skip
def test_bad_flags_are_usage_errors(tmp_path, capsys, flags, message):
    with pytest.raises(SystemExit) as exc:
        build(str(GOLDEN / "armchair.pcg"), "--out", str(tmp_path / "o"), *flags)
    assert exc.value.code == 2 and message in capsys.readouterr().err


# -- renders, endpoints, Ray, Ctrl+C --------------------------------------------------------------

# What the fixed-answer server does per shape (matched in each prompt): captions that fail each way
# a real endpoint can, and an instruction level that comes back empty.
SCRIPT = {
    "bar stool made of": "500",
    "bunk bed made of": "empty",
    "ceiling fan made of": "binary",
    "dog made of": "slow",
    "bicycle wheel made of": "403",
    "armchair made of": "empty-long",
}


def endpoint_source(folder: pathlib.Path) -> pathlib.Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("armchair", "bar_stool", "bunk_bed", "ceiling_fan", "dog", "bicycle_wheel"):
        shutil.copy(GOLDEN / f"{name}.pcg", folder / f"{name}.pcg")
    shutil.copy(CHAIR, folder / "chair.json")
    (folder / "garbage.json").write_bytes(b"\x00\x01{not json")
    return folder


def endpoint_build(
    src: pathlib.Path, out: pathlib.Path, server: Server, *more: str
) -> subprocess.CompletedProcess[str]:
    argv = [sys.executable, "-m", "proc3d.cli", "dataset", "build", str(src), "--out", str(out), "--samples", "2",
            "--size", "64", "--caption-model", "llava-fixed", "--base-url", server.url, "--model", "llama-fixed",
            "--timeout", "1", "--caption-concurrency", "2", "--instruct-concurrency", "2", *more]  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k not in ENV_NAMES}
    return subprocess.run(argv, capture_output=True, text=True, env=env, timeout=900, preexec_fn=default_signals)


@pytest.fixture(scope="module")
def endpoint_runs(tmp_path_factory: pytest.TempPathFactory, blender_python: str) -> dict[str, object]:
    """The same sources built by the local engine and by a real local Ray, against one server."""
    base = tmp_path_factory.mktemp("endpoints")
    src = endpoint_source(base / "src")
    server = Server("llava-fixed", "llama-fixed", 128, SCRIPT).start()  # 2×2 tiles of 64 px
    try:
        local = endpoint_build(src, base / "local", server, "-j", "2")
        seen_local = list(server.seen)
        most = server.most_in_flight
        ray = endpoint_build(src, base / "ray", server, "--engine", "ray", "-j", "2")
    finally:
        server.stop()
    return {"base": base, "local": local, "ray": ray, "seen": seen_local, "most": most, "problems": server.problems}


def test_vision_captions_get_the_image_model_and_prompt_and_failures_are_per_item(endpoint_runs):
    local = endpoint_runs["local"]
    assert local.returncode == 1, local.stderr  # some items failed, and said so
    assert endpoint_runs["problems"] == []  # every request had the image, the model and the prompt
    seen = endpoint_runs["seen"]
    captions = [s for s in seen if s["vision"]]
    assert {s["model"] for s in captions} == {"llava-fixed"}
    assert any("chair made of" in s["prompt"] for s in captions)
    assert {s["model"] for s in seen if not s["vision"]} == {"llama-fixed"}
    assert endpoint_runs["most"] <= 2  # the concurrency limit per endpoint
    out = endpoint_runs["base"] / "local"
    failures = {(f["item"], f["stage"]): f["reason"] for f in rows(out / "failures.jsonl")}
    assert failures[("bar_stool@0", "caption")].startswith("PCG605") and "(500)" in failures[("bar_stool@0", "caption")]
    assert "empty or not text" in failures[("bunk_bed@0", "caption")]
    assert "empty or not text" in failures[("ceiling_fan@1", "caption")]
    assert failures[("dog@0", "caption")].startswith("PCG604")  # the timeout
    assert failures[("bicycle_wheel@1", "caption")].startswith("PCG601")  # a 4xx: the key refused
    assert "empty or not text" in failures[("armchair@0/long", "instruct")]
    assert ("garbage", "source") in failures
    pairs = rows(out / "pairs.jsonl")
    assert {p["item"] for p in pairs} == {"armchair@0", "armchair@1", "chair@0", "chair@1"}
    assert len(pairs) == 2 * 2 + 2 * 3  # the armchair lost its long instructions only
    chair = next(p for p in pairs if p["item"] == "chair@0" and p["level"] == "short")
    assert chair["caption"].startswith("A sturdy chair seen from four sides")
    assert (
        chair["instruction"] == "Please make me a short chair." and chair["instruction_source"] == "model:llama-fixed"
    )
    image = out / chair["image"]
    assert image.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (out / "card.md").read_text()
    assert "by the vision model llava-fixed" in md and "by the text model llama-fixed" in md
    card = json.loads((out / "card.json").read_text())
    assert (card["failed_items"], card["failed_pairs"]) == (1 + 5 * 2, 2)  # garbage, five shapes' captions
    assert "Traceback" not in local.stderr


def test_ray_and_local_engines_give_byte_identical_output(endpoint_runs):
    ray = endpoint_runs["ray"]
    assert ray.returncode == 1, ray.stderr
    base = endpoint_runs["base"]
    local_files, ray_files = files(base / "local"), files(base / "ray")
    assert set(local_files) == set(ray_files)
    assert [n for n in local_files if local_files[n] != ray_files[n]] == []  # outputs, renders and cache alike
    assert sum(n.endswith(".png") for n in local_files) == 7 * 2  # seven shapes' two settings each, rendered


def test_a_rerun_reuses_every_result_and_asks_only_what_failed(endpoint_runs):
    base = endpoint_runs["base"]
    out = base / "rerun"  # a copy: the other tests read the first run's folders
    shutil.copytree(base / "local", out)
    before = {n: b for n, b in files(out).items() if n.startswith("cache/")}
    server = Server("llava-fixed", "llama-fixed", 128, {}).start()  # now nothing fails
    try:
        again = endpoint_build(base / "src", out, server, "-j", "2")
    finally:
        server.stop()
    after = files(out)
    assert all(after[n] == b for n, b in before.items())
    # Only what failed before is asked again: 10 captions (bar stool, bunk bed, fan, dog and wheel,
    # at 2 settings), their 30 instructions and the armchair's 2 long ones.
    assert len([s for s in server.seen if s["vision"]]) == 10
    assert len([s for s in server.seen if not s["vision"]]) == 30 + 2
    assert again.returncode == 1 and "garbage" in again.stderr  # the source is still garbage


def test_requests_spread_over_endpoints_each_with_its_own_limit(tmp_path, capsys):
    src = furniture_source(tmp_path / "src", 3)
    servers = [Server("none", "llama-fixed", 0, {}).start() for _ in range(2)]
    for srv in servers:
        srv.delay = 0.05
    try:
        urls = [arg for srv in servers for arg in ("--base-url", srv.url)]
        argv = [str(src), "--out", str(tmp_path / "out"), "--no-render", "--model", "llama-fixed", *urls]
        assert build(*argv, "--instruct-concurrency", "2") == 0
    finally:
        for srv in servers:
            srv.stop()
    assert [len(srv.seen) for srv in servers] == [9, 9]  # 6 items × 3 levels, taken in turn
    assert [srv.most_in_flight for srv in servers] == [2, 2]
    assert "by the text model llama-fixed" in (tmp_path / "out" / "card.md").read_text()


def test_a_render_that_fails_is_recorded_per_item(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PROC3D_BLENDER_PYTHON", "/bin/false")  # a Blender that stops at once
    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(GOLDEN / "armchair.pcg", src / "armchair.pcg")
    out = tmp_path / "out"
    assert build(str(src), "--out", str(out), "--samples", "2") == 1
    failures = rows(out / "failures.jsonl")
    assert [(f["item"], f["stage"]) for f in failures] == [("armchair@0", "render"), ("armchair@1", "render")]
    assert failures[0]["reason"].startswith("Blender stopped (1)")
    assert rows(out / "pairs.jsonl") == [] and not (out / "cache" / "render").exists()


def test_ctrl_c_stops_cleanly_and_the_next_run_resumes(tmp_path):
    src = furniture_source(tmp_path / "src", 2)
    server = Server("none", "llama-fixed", 0, {}).start()
    server.delay = 0.3
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "proc3d.cli", "dataset", "build", str(src), "--out", str(out), "--no-render",
            "--samples", "2", "--base-url", server.url, "--model", "llama-fixed",
            "--instruct-concurrency", "1"]  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k not in ENV_NAMES}
    try:
        proc = subprocess.Popen(
            argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, preexec_fn=default_signals
        )
        deadline = time.monotonic() + 120
        while len([s for s in server.seen if not s["vision"]]) < 4 and time.monotonic() < deadline:
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130, err
        assert "interrupted" in err and "run the same command again to resume" in err and "Traceback" not in err
        assert not (out / "pairs.jsonl").exists()  # no outputs from an interrupted run
        kept = len(list((out / "cache" / "instruct").rglob("*.json")))
        assert kept >= 3
        asked = len(server.seen)
        server.delay = 0.0
        done = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=300)
        assert done.returncode == 0, done.stderr
        assert int(summary_row(done.stderr, "instruct")[1]) == kept  # what finished before was not asked again
        assert len(server.seen) - asked == 12 * 2 - kept
    finally:
        server.stop()
    pairs = rows(out / "pairs.jsonl")
    assert len(pairs) == 4 * 2 * 3 and all(p["instruction"].startswith("Please make me a ") for p in pairs)


def test_the_embedded_model_writes_instructions_when_asked(tmp_path, llama_python, capsys):
    out = tmp_path / "out"
    assert (
        build(str(GOLDEN / "armchair.pcg"), "--out", str(out), "--no-render", "--samples", "1", "--local-instruct") == 0
    )
    pairs = rows(out / "pairs.jsonl")
    assert [p["level"] for p in pairs] == ["long", "medium", "short"]
    assert {p["instruction_source"] for p in pairs} == {"model:smollm2-135m-instruct"}
    templated = {lv: describe.template(lv, *_facts_and_size("armchair")) for lv in describe.LEVELS}
    assert all(p["instruction"] and p["instruction"] != templated[p["level"]] for p in pairs)
    assert "by the text model smollm2-135m-instruct" in (out / "card.md").read_text()


def _facts_and_size(name: str) -> tuple[dict, list[float]]:
    [v] = validate_unit([(f"{name}.pcg", (GOLDEN / f"{name}.pcg").read_text())])
    return v["facts"], v["size"]


def _process_tree(marker: str) -> list[int]:
    """Processes whose command line names `marker`, and all their descendants."""
    parent: dict[int, int] = {}
    marked: set[int] = set()
    for proc in pathlib.Path("/proc").glob("[0-9]*"):
        try:
            stat = (proc / "stat").read_text()
            cmdline = (proc / "cmdline").read_bytes().decode(errors="replace")
        except OSError:
            continue
        parent[int(proc.name)] = int(stat.rsplit(")", 1)[1].split()[1])
        if marker in cmdline:
            marked.add(int(proc.name))
    found, grew = set(marked), True
    while grew:
        new = {p for p, pp in parent.items() if pp in found and p not in found}
        found |= new
        grew = bool(new)
    return sorted(found)


def test_a_ray_cluster_started_by_ray_start_is_joined_by_address(tmp_path, blender_python):
    import secrets
    import socket
    import tempfile

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    temp = tempfile.mkdtemp(prefix="pr-", dir="/tmp")  # short: Ray's socket paths under it have a limit
    ray = pathlib.Path(sys.executable).parent / "ray"
    # `ray start` with token authentication wants the token to exist (a fresh machine has no
    # ~/.ray/auth_token): one of the kind Ray generates (secrets.token_hex(32)), for this test only.
    token = {"RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": secrets.token_hex(32)}
    env = {k: v for k, v in os.environ.items() if k not in ENV_NAMES} | token
    start = [str(ray), "start", "--head", "--port", str(port), "--num-cpus", "2", "--disable-usage-stats",
             "--include-dashboard=false", "--temp-dir", temp]  # fmt: skip
    try:
        up = subprocess.run(start, capture_output=True, text=True, env=env, timeout=120)
        assert up.returncode == 0, up.stderr
        argv = ["dataset", "build", str(GOLDEN / "armchair.pcg"), "--out", "OUT", "--samples", "2", "--size", "32"]
        joined = subprocess.run(
            [sys.executable, "-m", "proc3d.cli", *argv, "--engine", "ray", "--address", f"127.0.0.1:{port}"],
            capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600,
        )  # fmt: skip
        assert joined.returncode == 0, joined.stderr
    finally:
        pids = _process_tree(temp)
        for pid in pids:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGTERM)
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and any(pathlib.Path(f"/proc/{p}").exists() for p in pids):
            time.sleep(0.2)
        for pid in pids:  # gcs_server does not always heed SIGTERM
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        time.sleep(0.5)  # a killed process's last writes land before its folder goes
        shutil.rmtree(temp, ignore_errors=True)
    local = tmp_path / "local"
    assert build(str(GOLDEN / "armchair.pcg"), "--out", str(local), "--samples", "2", "--size", "32") == 0
    joined_files, local_files = files(tmp_path / "OUT"), files(local)
    assert [n for n in local_files if local_files[n] != joined_files.get(n)] == []
    assert rows(local / "pairs.jsonl")[0]["source"] == str(GOLDEN / "armchair.pcg")


def test_every_extraction_input_is_a_source_partnet_folders_and_meshes_too(tmp_path, capsys):
    import trimesh

    src = tmp_path / "src"
    shape = src / "partnet" / "172"
    (shape / "objs").mkdir(parents=True)
    for name, (lo, hi) in {"seat": ((0, 0, 0.4), (0.5, 0.5, 0.45)), "leg": ((0, 0, 0), (0.05, 0.05, 0.4))}.items():
        box = trimesh.creation.box(bounds=[lo, hi])
        (shape / "objs" / f"{name}.obj").write_text("".join(f"v {x} {y} {z}\n" for x, y, z in box.vertices))
    tree = [{"name": "chair", "id": 0, "children": [{"name": "chair_seat", "id": 1, "objs": ["seat"]},
                                                    {"name": "chair_base", "id": 2, "objs": ["leg"]}]}]  # fmt: skip
    (shape / "result_after_merging.json").write_text(json.dumps(tree))
    scene = trimesh.Scene()
    scene.add_geometry(trimesh.creation.box((0.1, 0.1, 0.5)), node_name="leg.001", geom_name="leg.001")
    scene.add_geometry(trimesh.creation.box((0.6, 0.6, 0.05)), node_name="seat", geom_name="seat")
    scene.export(str(src / "stool.glb"))
    shutil.copy(CHAIR, src / "structurenet.json")
    out = tmp_path / "out"
    assert build(str(src), "--out", str(out), "--no-render") == 0
    assert {p["shape"] for p in rows(out / "pairs.jsonl")} == {"partnet/172", "stool", "structurenet"}
    alone = tmp_path / "alone"
    assert build(str(shape), "--out", str(alone), "--no-render") == 0  # the shape folder itself
    pairs = rows(alone / "pairs.jsonl")
    assert {p["shape"] for p in pairs} == {"172"} and {p["category"] for p in pairs} == {"chair"}


def test_programs_do_not_depend_on_where_src_lies_and_copies_are_exact_duplicates(tmp_path, capsys):
    for folder in ("a", "b/deeper"):
        (tmp_path / folder).mkdir(parents=True)
        shutil.copy(CHAIR, tmp_path / folder / "chair.json")
    shutil.copy(CHAIR, tmp_path / "a" / "chair_copy.json")
    assert build(str(tmp_path / "a"), "--out", str(tmp_path / "out_a"), "--no-render") == 0
    assert build(str(tmp_path / "b" / "deeper"), "--out", str(tmp_path / "out_b"), "--no-render") == 0
    a, b = rows(tmp_path / "out_a" / "pairs.jsonl"), rows(tmp_path / "out_b" / "pairs.jsonl")
    assert [p["program"] for p in a] == [p["program"] for p in b]  # the same program, from anywhere
    assert str(tmp_path) not in a[0]["program"] and "from chair.json" in a[0]["program"].splitlines()[0]
    assert rows(tmp_path / "out_a" / "duplicates.jsonl") == [
        {"duplicate_of": "chair@0", "item": "chair_copy@0", "measure": "exact"}
    ]
    before = files(tmp_path / "out_a")
    assert build(str(tmp_path / "a"), "--out", str(tmp_path / "out_a"), "--no-render") == 0
    assert files(tmp_path / "out_a") == before  # the copy's program is its own, so a rerun is the same


def test_an_out_folder_inside_src_is_not_read_as_sources(tmp_path, capsys):
    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(CHAIR, src / "chair.json")
    for _ in range(2):
        assert build(str(src), "--out", str(src / "ds"), "--no-render") == 0
    assert rows(src / "ds" / "failures.jsonl") == [] and len(rows(src / "ds" / "pairs.jsonl")) == 3


FAKE_BLENDER = """#!{python}
# A stand-in for Blender's python that fails on purpose: it draws no picture, it writes a 1-pixel
# PNG per program, and it dies (as a segfault would) on the program whose graph holds 0.777.
import json, os, struct, sys, time, zlib
job = json.load(open(sys.argv[3]))
def chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
png = b"\\x89PNG\\r\\n\\x1a\\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 1, 1, 8, 2, 0, 0, 0))
png += chunk(b"IDAT", zlib.compress(b"\\x00\\xff\\xff\\xff")) + chunk(b"IEND", b"")
with open(os.environ["FAKE_BLENDER_LOG"], "a") as log:
    log.write(str(len(job["shots"])) + "\\n")
for shot in job["shots"]:
    if "0.777" in json.dumps(shot["graph"]):
        os._exit(139)
    time.sleep(float(os.environ.get("FAKE_BLENDER_SECONDS", "0")))
    open(shot["out"], "wb").write(png)
"""


def test_one_program_that_crashes_blender_costs_only_itself(tmp_path, monkeypatch, capsys):
    fake = tmp_path / "fake_blender"
    fake.write_text(FAKE_BLENDER.format(python=sys.executable))
    fake.chmod(0o755)
    log = tmp_path / "blender.log"
    monkeypatch.setenv("PROC3D_BLENDER_PYTHON", str(fake))
    monkeypatch.setenv("FAKE_BLENDER_LOG", str(log))
    src = tmp_path / "src"
    src.mkdir()
    for i in range(6):
        size = "0.777" if i == 2 else f"0.{i + 1}"
        (src / f"box{i}.pcg").write_text(f"out cube(size=({size}, 1, 1))\n")
    out = tmp_path / "out"
    args = [str(src), "--out", str(out), "--samples", "1", "--render-batch", "8", "-j", "1"]
    assert build(*args) == 1
    failures = rows(out / "failures.jsonl")
    assert [(f["item"], f["stage"]) for f in failures] == [("box2@0", "render")]
    assert failures[0]["reason"].startswith("Blender stopped (139)")
    assert len(rows(out / "pairs.jsonl")) == 5 * 3
    assert log.read_text().split() == ["6", "3"]  # the batch, then the three after the crasher
    log.write_text("")
    assert build(*args) == 1
    assert log.read_text().split() == ["1"]  # a rerun renders only the one that failed
    log.write_text("")
    capsys.readouterr()
    assert build(*args, "--size", "32") == 1
    err = capsys.readouterr().err
    assert summary_row(err, "validate")[:2] == ["0", "6"]  # another size: only the renders again
    assert summary_row(err, "render")[:2] == ["5", "0"]


def test_a_local_worker_that_dies_fails_its_unit_and_the_pool_goes_on():
    from proc3d.dataset.engines import Failed, LocalEngine

    engine = LocalEngine(2)
    try:
        units = [(abs, (-1,)), (os._exit, (1,)), *[(abs, (-n,)) for n in range(2, 12)]]
        results = dict(engine.run(units, "cpu", 0, serial=True))
    finally:
        engine.close()
    assert isinstance(results[1], Failed) and "worker process died" in results[1].reason
    assert [results[i] for i in range(len(units)) if i != 1] == [1, *range(2, 12)]


def test_a_unit_that_fails_whole_is_retried_item_by_item(tmp_path):
    from proc3d.dataset.engines import Failed
    from proc3d.dataset.pipeline import Config, Run

    class Picky:
        """An engine on which a unit of more than one item fails, as if its worker had died."""

        name, workers = "picky", 1
        calls: ClassVar[list[int]] = []

        def run(self, units, kind, limit, lanes=(), serial=False):
            for i in range(len(units)):
                fn, args = units[i]
                self.calls.append(len(args[0]))
                yield i, (Failed("worker died") if len(args[0]) > 1 else fn(*args))

        def close(self):
            pass

    run = Run(Config(sources=[str(GOLDEN / "armchair.pcg")], out=str(tmp_path)), Picky())
    items = run.validate(run.source(find_sources([str(GOLDEN / "armchair.pcg")])))
    assert len(items) == 4 and run.failures == [] and run.stats["validate"].done == 4
    assert Picky.calls == [1, 4, 1, 1, 1, 1]  # the source; four items at once, then one by one


def test_ctrl_c_while_rendering_stops_workers_and_blender_and_leaves_nothing_behind(tmp_path):
    fake = tmp_path / "fake_blender"
    fake.write_text(FAKE_BLENDER.format(python=sys.executable))
    fake.chmod(0o755)
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    src = tmp_path / "src"
    src.mkdir()
    for i in range(8):
        (src / f"box{i}.pcg").write_text(f"out cube(size=(0.{i + 1}, 1, 1))\n")
    env = {k: v for k, v in os.environ.items() if k not in ENV_NAMES} | {
        "PROC3D_BLENDER_PYTHON": str(fake), "FAKE_BLENDER_LOG": str(tmp_path / "log"),
        "FAKE_BLENDER_SECONDS": "2", "TMPDIR": str(scratch),
    }  # fmt: skip
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "proc3d.cli", "dataset", "build", str(src), "--out", str(out), "--samples", "1",
            "-j", "2", "--render-batch", "2"]  # fmt: skip
    # As from a terminal: SIGINT at its default. An xdist worker may ignore it, and Python started
    # with SIGINT ignored keeps ignoring it (no KeyboardInterrupt), as under nohup.
    proc = subprocess.Popen(
        argv, stderr=subprocess.PIPE, text=True, env=env, start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while not list((out / "cache" / "render").rglob("*.png")) and time.monotonic() < deadline:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl+C: to the whole process group
    start = time.monotonic()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and time.monotonic() - start < 10, err
    assert "Traceback" not in err and "run the same command again to resume" in err
    time.sleep(0.5)
    assert _process_tree(str(fake)) == []  # no Blender left running
    assert [p.name for p in scratch.iterdir()] == []  # no render folder left behind
    rendered = len(list((out / "cache" / "render").rglob("*.png")))
    assert 1 <= rendered < 8
    env["FAKE_BLENDER_SECONDS"] = "0"
    again = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=300)
    assert again.returncode == 0, again.stderr
    assert summary_row(again.stderr, "render")[:2] == [str(8 - rendered), str(rendered)]
