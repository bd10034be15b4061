"""Benchmark: the browser editor's latency (`pcgc serve` + headless Chromium) against Blender's edit.

    python tools/bench_editor.py [--moves 60] [--keystrokes 15]

For examples/table.pcg, examples/office_chair.pcg and the chair of 100 cube parts (tools/bench_edit.py)
it serves the file, opens the page in headless Chromium (SwiftShader WebGL) and moves one float
parameter --moves times through the page's slider path (`pcgcEditor.setParam`), one move at a time:
the next starts only when the previous one's frame is on screen, so no two moves are merged. The first
5 are warm-up. From the page's `pcgcEditor.timings` it reports median and p95 of:
- total = rendered - input (slider input event to pixels, gl.finish included);
- ours = uploaded - input (up to the buffers updated, before the render call: the 5 ms goal);
- its parts: server compute (Model.set + mesh, from the frame header), transfer + framing
  (received - sent - compute), page decode + buffer update (uploaded - received), and render
  (rendered - uploaded, SwiftShader software rendering; three.js's GL buffer upload is in here).
Then keystroke -> new shape on a 100-line program (the chair of 96 parts): --keystrokes text changes
of one number on one line (as typing, so through the page's compile debounce), each timed in the page
from before `setText` to the moment the compile frame is applied. Blender's edit latency for the same
three graphs is measured in the same run exactly as tools/bench_edit.py does (proc3d/blender_runner.py).
"""

from __future__ import annotations

import argparse
import contextlib
import pathlib
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from typing import Any

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tools")]

from bench_edit import blender_edits, chair, float_param  # noqa: E402
from playwright.sync_api import Browser, Page, sync_playwright  # noqa: E402

from proc3d.backends.blender_graph import blender_graph  # noqa: E402
from proc3d.diagnostics import Source  # noqa: E402
from proc3d.driver import check_source  # noqa: E402
from proc3d.serve.session import Session  # noqa: E402

WARMUP = 5
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
# The page's compile debounce, read from its source so the report follows the page.
DEBOUNCE_MS = int(re.findall(r"COMPILE_DELAY_MS = (\d+)", (ROOT / "web/src/main.js").read_text())[0])

# Turns pcgcEditor.frames into an accessor: main.js's `hooks.frames += 1` (right after a frame is
# applied and rendered) then resolves the promises of nextFrame(), with the time it happened. Waiting
# on that instead of polling from Python keeps the CDP traffic and the 2 cores out of the timings.
# page.evaluate goes through CDP, not eval, so it works under the page's CSP.
INSTALL_JS = """() => {
  const h = window.pcgcEditor;
  let count = h.frames;
  const waiters = [];
  Object.defineProperty(h, "frames", {
    get: () => count,
    set: (v) => { count = v; const t = performance.now(); waiters.splice(0).forEach((w) => w(t)); },
  });
  h.nextFrame = () => new Promise((resolve, reject) => {
    waiters.push(resolve);
    setTimeout(() => reject(new Error("no frame within 20 s")), 20000);  // a hang guard, not a limit
  });
}"""

# One slider move: the same path as an input event; returns the move's timing record.
MOVE_JS = """async ([name, value]) => {
  const h = window.pcgcEditor;
  const before = h.timings.length;
  const next = h.nextFrame();
  if (!h.setParam(name, value)) throw new Error(`no parameter ${name}`);
  await next;
  while (h.timings.length === before) await h.nextFrame();  // a frame that was not this set's
  return h.timings[h.timings.length - 1];
}"""

# One keystroke: [ms from just before the text change to the new program's frame applied, ms of that
# spent applying it (from the page's "pcgc:frame" mark, made when the frame is decoded)].
KEYSTROKE_JS = """async (text) => {
  const h = window.pcgcEditor;
  const next = h.nextFrame();
  const t0 = performance.now();
  h.setText(text);
  const t1 = await next;
  return [t1 - t0, t1 - performance.getEntriesByName("pcgc:frame").at(-1).startTime];
}"""


def p95(xs: list[float]) -> float:
    return statistics.quantiles(xs, n=20, method="inclusive")[-1]


def cell(xs: list[float]) -> str:
    return f"{statistics.median(xs):.2f} / {p95(xs):.2f}"


@contextlib.contextmanager
def editor(browser: Browser, path: pathlib.Path) -> Iterator[Page]:
    """`pcgc serve PATH` and a page on it, ready (first program shown); both stopped afterwards."""
    with tempfile.TemporaryFile("w+") as log:  # a file, not a pipe: a full pipe would block the server
        server = subprocess.Popen(
            [sys.executable, "-m", "proc3d.cli", "serve", str(path), "--port", "0"], cwd=ROOT, stderr=log
        )
        context = None
        try:
            url = None
            for _ in range(600):  # up to 30 s for the server to print its URL
                log.seek(0)
                found = re.search(r"http://127\.0\.0\.1:\d+/\?token=\S+", log.read())
                if found or server.poll() is not None:
                    url = found and found[0]
                    break
                time.sleep(0.05)
            if not url:
                log.seek(0)
                raise RuntimeError(f"pcgc serve {path} did not start:\n{log.read()}")
            context = browser.new_context(viewport={"width": 1280, "height": 800})
            page = context.new_page()
            page.on("dialog", lambda d: d.accept())  # the page's beforeunload after edits
            page.goto(url)
            page.evaluate("() => window.pcgcEditor.ready")
            page.evaluate(INSTALL_JS)
            yield page
        finally:
            if context is not None:
                context.close()
            server.send_signal(signal.SIGINT)
            try:
                server.wait(10)
            except subprocess.TimeoutExpired:
                server.kill()
                server.wait()


def slider(page: Page, param: str, values: list[float], moves: int) -> dict[str, Any]:
    records = [page.evaluate(MOVE_JS, [param, values[i % len(values)]]) for i in range(moves)][WARMUP:]

    def of(f: Any) -> list[float]:
        return [float(f(r)) for r in records]

    return {
        "total": of(lambda r: r["rendered"] - r["input"]),
        "ours": of(lambda r: r["uploaded"] - r["input"]),
        "compute": of(lambda r: r["compute_ms"]),
        "transfer": of(lambda r: r["received"] - r["sent"] - r["compute_ms"]),
        "decode": of(lambda r: r["uploaded"] - r["received"]),
        "render": of(lambda r: r["rendered"] - r["uploaded"]),
        "bytes": of(lambda r: r["bytes"]),
        "vertices": int(page.evaluate("() => window.pcgcEditor.positions().length / 3")),
    }


def keystrokes(page: Page, n: int) -> list[list[float]]:
    """n edits of one literal on line 4 (part0's width factor), alternating between two values."""
    lines = page.evaluate("() => window.pcgcEditor.getText()").split("\n")
    texts = []
    for factor in ("0.12", "0.10"):
        lines[3] = re.sub(r"seat_width \* [0-9.]+", f"seat_width * {factor}", lines[3])
        texts.append("\n".join(lines))
    return [page.evaluate(KEYSTROKE_JS, texts[i % 2]) for i in range(n)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--moves", type=int, default=60)
    ap.add_argument("--keystrokes", type=int, default=15)
    args = ap.parse_args()
    if args.moves < WARMUP + 2 or args.keystrokes < 2:
        ap.error(f"--moves needs at least {WARMUP + 2} and --keystrokes at least 2")
    with tempfile.TemporaryDirectory() as tmp:
        cases = [("table", ROOT / "examples/table.pcg"), ("office_chair", ROOT / "examples/office_chair.pcg")]
        for name, parts in (("chair-100", 100), ("chair-96", 96)):
            (pathlib.Path(tmp) / f"{name}.pcg").write_text(chair(parts))
        cases.append(("chair-100", pathlib.Path(tmp) / "chair-100.pcg"))
        ks_path = pathlib.Path(tmp) / "chair-96.pcg"
        ks_lines = len(ks_path.read_text().splitlines())

        rows, jobs = [], []
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path="/usr/bin/chromium", headless=True, args=CHROMIUM_ARGS)
            try:
                for name, path in cases:
                    prog = check_source(Source(path.read_text(), str(path)))
                    fp = float_param(prog)
                    assert fp is not None, f"{name} has no float parameter with a range"
                    param, values = fp
                    with editor(browser, path) as page:
                        rows.append((name, param, slider(page, param, values, args.moves)))
                    jobs.append({"graph": blender_graph(prog), "param": param, "values": values})
                with editor(browser, ks_path) as page:
                    ks = keystrokes(page, args.keystrokes)
            finally:
                browser.close()
        # What the server does per keystroke (check, Model, mesh, full frame), in this process.
        session, text, compiles = Session(), ks_path.read_text(), []
        for i in range(5):
            t = time.perf_counter()
            session.compile(i, text, {}, "chair-96.pcg")
            compiles.append((time.perf_counter() - t) * 1e3)
    theirs = blender_edits(jobs)

    n = args.moves - WARMUP
    print(f"## Slider move -> frame ({n} moves after {WARMUP} warm-up; ms, median / p95)\n")
    heads = ("program", "param", "verts", "frame B", "total", "ours", "compute", "transfer", "decode+upd", "render")
    print("| " + " | ".join(heads) + " |")
    print("|" + "---|" * len(heads))
    for name, param, r in rows:
        keys = ("total", "ours", "compute", "transfer", "decode", "render")
        cells = [name, param, str(r["vertices"]), f"{statistics.median(r['bytes']):.0f}", *(cell(r[k]) for k in keys)]
        print("| " + " | ".join(cells) + " |")

    print(f"\n## Against Blender's edit (median of {len(jobs[0]['values'])} edits, as tools/bench_edit.py)\n")
    print("| program | ours total | ours compute | blender edit | total / bl | compute / bl |")
    print("|---|---|---|---|---|---|")
    for (name, _, r), b in zip(rows, theirs, strict=True):
        tot, comp = statistics.median(r["total"]), statistics.median(r["compute"])
        be = statistics.median(b["edits"]) * 1e3
        print(f"| {name} | {tot:.2f} | {comp:.2f} | {be:.2f} | {tot / be:.2f} | {comp / be:.2f} |")

    print(f"\n## Keystroke -> new shape ({ks_lines}-line program chair-96, {len(ks)} edits; ms)\n")
    total, apply = [k[0] for k in ks], [k[1] for k in ks]
    print("| measure | median / p95 |\n|---|---|")
    print(f"| text change -> compile frame applied | {cell(total)} |")
    print(
        f"| the same less the {DEBOUNCE_MS} ms debounce (COMPILE_DELAY_MS) | {cell([t - DEBOUNCE_MS for t in total])} |"
    )
    print(f"| of which the page applying the frame (decoded -> drawn) | {cell(apply)} |")
    print(f"| server compile alone (check + Model + mesh + frame, in this process, 5 runs) | {cell(compiles)} |")
    print(
        "\n(page times are performance.now(), which Chromium rounds to 0.1 ms on a page without cross-origin isolation)"
    )


if __name__ == "__main__":
    main()
