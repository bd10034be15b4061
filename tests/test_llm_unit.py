"""The parts of generation and editing that need no model: prompt, retrieval, edits, repair text."""

from __future__ import annotations

import os

import pytest
from conftest import ROOT, check

from proc3d.diagnostics import PCGError
from proc3d.ir import table
from proc3d.llm import prompt
from proc3d.llm.edit import apply_values, parameter_table, rewrite_defaults, values_grammar
from proc3d.llm.generate import (
    compile_errors,
    extract_program,
    fallback_output,
    repair_request,
    scope_of,
    shown_output,
)
from proc3d.llm.store import Store

TABLE = (ROOT / "examples" / "table.pcg").read_text(encoding="utf-8")


def test_system_prompt_is_the_node_table():
    text = prompt.system_prompt()
    for node in (*table.GEOMETRY_NODES, *table.LOWERED_NODES):
        assert f"\n{node.name}(" in text  # every geometry node, with its signature
    for s in table.SUGAR:
        assert s.doc.replace("`", "") in text
    assert 'fill="ngon|triangles|none"' in text and "clamp=true|false" in text


def test_messages_put_examples_as_turns():
    store = Store.default()
    ex = store.retrieve("a dining chair", 2)
    msgs = prompt.messages("a dining chair", ex)
    assert [m["role"] for m in msgs] == ["system", "user", "assistant", "user", "assistant", "user"]
    assert msgs[2]["content"] == ex[0].program.rstrip("\n") + "\n"
    text = prompt.chatml(msgs)
    assert text.endswith("<|im_start|>assistant\n") and text.count("<|im_end|>") == 6


@pytest.mark.parametrize(
    "request_text", ["a table with four legs", "an office chair with wheels", TABLE + "make it taller"]
)
def test_the_embedded_models_prompt_fits_its_window(request_text):
    # SmolLM2's server answers a prompt over its 8k tokens with nothing (PCG609): the examples are
    # cut to what the system prompt and the program leave, at 2.2 characters a token (PCG measures
    # 2.4 in SmolLM2's tokenizer).
    from proc3d.llm.client import Client, Endpoint
    from proc3d.llm.generate import CHARS_PER_TOKEN, PROGRAM_ROOM, Generator
    from proc3d.llm.local import CONTEXT

    store = Store.default()
    small = Generator(Client(Endpoint("http://127.0.0.1:1/v1", "m", context=CONTEXT)), store)
    head = prompt.chatml(prompt.messages(request_text, small.examples_for(request_text)))
    assert (CONTEXT - PROGRAM_ROOM) * CHARS_PER_TOKEN * 0.8 < len(head) <= (CONTEXT - PROGRAM_ROOM) * CHARS_PER_TOKEN
    # A window nobody declared takes --example-chars as it is.
    large = Generator(Client(Endpoint("http://127.0.0.1:1/v1", "m")), store, example_chars=14000)
    assert sum(len(e.program) + len(e.instruction) for e in large.examples_for(request_text)) > 12000


def test_retrieval_is_bm25_and_deterministic():
    store = Store.default()
    assert {e.id for e in store.examples} >= {"table", "office_chair", "bunk_bed", "pedal_bin"}
    assert not {"many_parts", "every_node"} & {e.id for e in store.examples}  # compiler tests, not examples
    assert store.retrieve("an office chair with wheels", 3)[0].id == "office_chair"
    assert store.retrieve("a bunk bed with a ladder", 1)[0].id == "bunk_bed"
    assert [e.id for e in store.retrieve("a trash can", 5)] == [e.id for e in store.retrieve("a trash can", 5)]
    assert "office_chair" not in [e.id for e in store.retrieve("an office chair", 5, exclude="office_chair")]


def test_store_reads_dataset_jsonl(tmp_path):
    f = tmp_path / "pairs.jsonl"
    f.write_text('{"id": "chair_7", "instruction": "a stool with three legs", "program": "out cube()\\n"}\n')
    store = Store.default([str(f)])
    assert store.retrieve("a stool with three legs", 1)[0].id == "chair_7"


def test_extract_program_from_a_chat_reply():
    assert extract_program("Here:\n```pcg\nout cube()\n```\nEnjoy") == "out cube()\n"
    assert extract_program("out cube()") == "out cube()\n"
    assert extract_program("```\nout cube()\n") == "out cube()\n"  # an unclosed fence (cut output)


def test_repair_request_carries_diagnostics_and_line_numbers():
    bad = "in h = 1.0\nleg = cylinder(depth=h\nout leg\n"
    errors = compile_errors(bad)
    assert "PCG001" in errors
    text = repair_request(bad, errors)
    assert errors in text and "  2 | leg = cylinder(depth=h" in text and "whole corrected program" in text


def test_scope_and_fallback_output():
    scope = scope_of("in h = 1.0\nw = 2.0\nseat = cube()\nlegs = curve_circle()\nseat2 = cube()\n")
    assert str(scope.types["seat"]) == "mesh" and str(scope.types["h"]) == "float"
    assert scope.dynamic == {"h"}  # w is a constant
    assert "seat2" in scope.taken  # the same value as seat: not offered for use, still taken
    assert fallback_output(scope) == "out join(seat, legs)\n"
    check("seat = cube()\nlegs = curve_circle()\n" + fallback_output(scope))


def test_an_output_that_shows_no_part_shows_them_all():
    scope = scope_of("in h = 1.0\ntop = cube()\nlegs = cylinder(depth=h)\n")
    assert shown_output(scope, "out join(top, legs |> T(0, 0, 1))\n") == "out join(top, legs |> T(0, 0, 1))\n"
    assert shown_output(scope, "out line(1, 2)\n") == "out join(top, legs)\n"
    assert shown_output(scope_of("w = 2.0\n"), "out cube(size=w)\n") == "out cube(size=w)\n"  # no parts yet


def test_parametric_edit_changes_only_defaults():
    program = check(TABLE)
    changes = apply_values(program, "leg_height = 1.2\nlegs_on = false\nbogus = 3\n")
    assert {(c.name, c.new) for c in changes} == {("leg_height", 1.2), ("legs_on", False)}
    after = rewrite_defaults(TABLE, program, changes)
    changed = [(a, b) for a, b in zip(TABLE.splitlines(), after.splitlines(), strict=True) if a != b]
    assert changed == [
        (
            'in leg_height = 0.72 [0.2, 1.5] "Leg height" @legs',
            'in leg_height = 1.2 [0.2, 1.5] "Leg height" @legs',
        ),
        ('in legs_on = true "Legs" "Show the legs" @legs', 'in legs_on = false "Legs" "Show the legs" @legs'),
    ]
    check(after)


def test_parametric_edit_clamps_to_the_slider():
    program = check(TABLE)
    (c,) = apply_values(program, "leg_height = 9\n")
    assert c.new == 1.5 and "clamped" in c.note


def test_parametric_edit_that_changes_nothing_is_refused():
    with pytest.raises(PCGError) as err:
        apply_values(check(TABLE), "leg_height = 0.72\n")
    assert err.value.codes == ["PCG611"]


def test_values_grammar_names_only_parameters():
    program = check(TABLE)
    g = values_grammar(program)
    for p in program.params:
        assert f'"{p.name}"' in g
    assert "leg_radius (float) = 0.04 in [0.01, 0.2]" in parameter_table(program)


def test_model_output_is_only_compiled_never_run(tmp_path):
    # A hostile reply: code in Python and shell. It is parsed as PCG and refused with diagnostics.
    marker = tmp_path / "ran"
    reply = (
        f"```pcg\nimport os; os.system('touch {marker}')\n__import__('os').system('touch {marker}')\nout cube()\n```"
    )
    errors = compile_errors(extract_program(reply))
    assert "error[PCG" in errors and not marker.exists()


def test_the_embedded_server_takes_its_threads_from_the_environment(monkeypatch):
    from proc3d.llm.local import server_threads

    monkeypatch.delenv("PCGC_LLM_THREADS", raising=False)
    assert server_threads() == max(1, os.cpu_count() or 1)
    monkeypatch.setenv("PCGC_LLM_THREADS", "3")
    assert server_threads() == 3
    for bad in ("0", "two", "-1"):
        monkeypatch.setenv("PCGC_LLM_THREADS", bad)
        with pytest.raises(PCGError) as err:
            server_threads()
        assert err.value.codes == ["PCG606"] and f"PCGC_LLM_THREADS is '{bad}'" in str(err.value)
