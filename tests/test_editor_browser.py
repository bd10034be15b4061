"""The editor's page in a real browser: Debian's Chromium (headless, WebGL in SwiftShader), driven by
Playwright for Python, against a real `pcgc serve`. What the page shows is read back through its
`window.pcgcEditor` hooks (web/src/main.js) and compared with the reference evaluator.

The page's Content-Security-Policy has no 'unsafe-eval', so waiting is done by polling
`page.evaluate` (which the policy allows), never `wait_for_function`."""

from __future__ import annotations

import contextlib
import http.server
import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
from conftest import ROOT, _env_python, default_signals

from proc3d.diagnostics import Source
from proc3d.driver import check_source
from proc3d.geometry.model import Model

playwright_sync = pytest.importorskip("playwright.sync_api")

PCGC = [sys.executable, "-m", "proc3d.cli"]
TABLE = (ROOT / "examples" / "table.pcg").read_text()
CHROMIUM_ARGS = [
    "--no-sandbox",  # root, as CI runs
    "--enable-unsafe-swiftshader",  # headless Chromium 156 gives WebGL only with it
    "--use-angle=swiftshader",
    "--disable-background-networking",  # this machine's closed network refuses Chromium's own calls
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    executable = _env_python("chromium_env.sh")  # installs Debian's chromium; never Playwright's download
    with playwright_sync.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=executable, headless=True, args=CHROMIUM_ARGS)
        yield b
        b.close()


class Server:
    """`pcgc serve` in a child process, on a port and token we choose (so it can be restarted)."""

    def __init__(self, path: os.PathLike[str] | str, port: int = 0, token: str | None = None, env: dict | None = None):
        self.path, self.token = str(path), token or secrets.token_hex(24)
        self.port, self.env = port or _free_port(), env or {}
        self.proc: subprocess.Popen[str] | None = None
        self.start()

    def start(self) -> None:
        env = {**os.environ, "PCGC_SERVE_TOKEN": self.token, **self.env}
        self.proc = subprocess.Popen(
            [*PCGC, "serve", self.path, "--port", str(self.port)],
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
            env=env,
            preexec_fn=default_signals,
        )
        assert self.proc.stderr is not None
        line = self.proc.stderr.readline()
        while "token=" not in line:
            assert line, "pcgc serve ended before printing its URL"
            line = self.proc.stderr.readline()
        match = re.search(r"(http://\S+)", line)
        assert match
        self.url = match.group(1)

    def stop(self) -> str:
        assert self.proc is not None and self.proc.stderr is not None
        self.proc.send_signal(signal.SIGINT)
        assert self.proc.wait(30) == 0
        return self.proc.stderr.read()

    @property
    def origin(self) -> str:
        return f"http://127.0.0.1:{self.port}"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Any:
    d = tmp_path_factory.mktemp("programs")
    (d / "table.pcg").write_text(TABLE)
    return d


@pytest.fixture(scope="module")
def server(folder) -> Iterator[Server]:
    s = Server(folder / "table.pcg")
    yield s
    s.stop()


class Page:
    """A page of the editor with every console error, page error and failed request collected."""

    def __init__(self, browser: Any, url: str, ready: bool = True) -> None:
        self.context = browser.new_context(viewport={"width": 1400, "height": 860}, accept_downloads=True)
        self.page = self.context.new_page()
        self.errors: list[str] = []
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.on("requestfailed", lambda r: self.errors.append(f"failed: {r.url}"))
        self.page.on("dialog", lambda d: d.accept())  # the unsaved-work prompt on leaving
        self.page.goto(url)
        if ready:  # the first good program is on screen (an empty one never is)
            self.eval("() => window.pcgcEditor.ready")

    def eval(self, js: str, arg: Any = None) -> Any:
        return self.page.evaluate(js, arg)

    def until(self, js: str, arg: Any = None, timeout: float = 30) -> Any:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = self.eval(js, arg)
            if value:
                return value
            time.sleep(0.02)
        raise AssertionError(f"never true: {js}")

    def frames(self) -> int:
        return int(self.eval("() => window.pcgcEditor.frames"))

    def after_frame(self, action: Callable[[], Any]) -> None:
        """Do `action`, then wait for the frame it causes to be on screen."""
        before = self.frames()
        action()
        self.until("(n) => window.pcgcEditor.frames > n", before)

    def positions(self) -> np.ndarray:
        return np.array(self.eval("() => Array.from(window.pcgcEditor.positions())"), dtype=np.float32)

    def set_param(self, name: str, value: Any) -> None:
        self.after_frame(
            lambda: self.eval("([n, v]) => window.pcgcEditor.setParam(n, v, {finish: true})", [name, value])
        )

    def close(self) -> None:
        self.context.close()


@pytest.fixture
def page(browser, server) -> Iterator[Page]:
    p = Page(browser, server.url)
    yield p
    p.close()


def evaluator_positions(text: str, **values: Any) -> np.ndarray:
    model = Model(check_source(Source(text, "table.pcg")))
    if values:
        model.set(**values)
    return model.mesh().vertices.astype(np.float32).reshape(-1)


# ── the page ─────────────────────────────────────────────────────────────────────────────────


def test_the_page_loads_with_no_console_errors_and_shows_the_evaluators_shape(page):
    assert page.eval("() => window.pcgcEditor.connected")
    assert page.eval("() => window.pcgcEditor.triangleCount()") > 0
    assert np.array_equal(page.positions(), evaluator_positions(TABLE))
    assert sorted(page.eval("() => window.pcgcEditor.visibleParts()")) == ["legs", "top"]
    labels = page.page.locator("#param-pane").inner_text()
    assert "Leg height" in labels and "Table width" in labels  # the panel is the params contract
    time.sleep(0.5)  # late errors (a failed asset, a shader) arrive after ready
    assert page.errors == []


def test_moving_a_slider_gives_the_evaluators_vertices(page):
    before = page.positions()
    page.set_param("leg_height", 1.3)
    after = page.positions()
    assert not np.array_equal(before, after)
    assert np.array_equal(after, evaluator_positions(TABLE, leg_height=1.3))  # exact: the same float32s
    assert page.errors == []


def test_a_checkbox_hides_its_part(page):
    page.set_param("legs_on", False)
    assert page.eval("() => window.pcgcEditor.visibleParts()") == ["top"]
    assert np.array_equal(page.positions(), evaluator_positions(TABLE, legs_on=False))


def test_a_typo_shows_pcg012_inline_with_its_did_you_mean_and_the_last_shape_stays(page):
    shape = page.positions()
    page.eval("(t) => window.pcgcEditor.setText(t)", TABLE.replace("cylinder(radius", "cylnder(radius"))
    found = page.until("() => window.pcgcEditor.diagnostics().filter(d => d.message.startsWith('PCG012'))", timeout=10)
    assert found[0]["line"] == 11 and "did you mean 'cylinder'?" in found[0]["message"]
    assert np.array_equal(page.positions(), shape)
    assert "PCG012" in page.page.locator("#status").inner_text()
    page.page.locator(".cm-lintRange-error").first.wait_for()  # underlined in the code pane itself


def test_undo_restores_the_previous_shape_across_sliders_and_text(page):
    original = page.positions()
    page.set_param("leg_height", 0.4)
    moved = page.positions()
    edited = TABLE.replace("count=20", "count=4")  # a text edit (a new default would not move the kept value)
    page.after_frame(lambda: page.eval("(t) => window.pcgcEditor.setText(t)", edited))
    widened = page.positions()
    assert len({original.tobytes(), moved.tobytes(), widened.tobytes()}) == 3
    page.after_frame(lambda: page.eval("() => window.pcgcEditor.undo()"))
    assert np.array_equal(page.positions(), moved) and page.eval("() => window.pcgcEditor.getText()") == TABLE
    page.after_frame(lambda: page.eval("() => window.pcgcEditor.undo()"))
    assert np.array_equal(page.positions(), original)
    page.after_frame(lambda: page.page.keyboard.press("Control+Shift+Z"))  # redo, from the keyboard
    assert np.array_equal(page.positions(), moved)


def test_a_program_over_the_budget_shows_pcg400_and_the_page_stays_live(page):
    page.eval("(t) => window.pcgcEditor.setText(t)", "out grid(vertices_x=1000, vertices_y=1000)\n")
    page.until("() => window.pcgcEditor.diagnostics().some(d => d.message.startsWith('PCG400'))", timeout=20)
    page.after_frame(lambda: page.eval("(t) => window.pcgcEditor.setText(t)", TABLE))
    assert np.array_equal(page.positions(), evaluator_positions(TABLE))


def test_an_exported_glb_passes_the_khronos_validator(page, tmp_path, validate):
    page.page.select_option("#export-target", "glb")
    with page.page.expect_download() as download:
        page.page.click("#export-button")
    glb = tmp_path / download.value.suggested_filename
    download.value.save_as(glb)
    assert glb.name == "table.glb"
    (report,) = validate([glb])
    assert report["errors"] == 0 and report["warnings"] == 0, report


# ── security, from a browser ─────────────────────────────────────────────────────────────────


def test_a_wrong_token_another_origin_and_a_path_out_are_refused(browser, server):
    context = browser.new_context()
    try:
        page = context.new_page()
        wrong = page.goto(server.url.split("?")[0] + "?token=" + "0" * 48)
        assert wrong is not None and wrong.status == 403 and "PCG703" in page.content()
        # Another site the user visits: its script may call the editor, but not with its Origin.
        with _other_site() as other:
            page.goto(other)
            fetched = page.evaluate(
                """async (url) => {
                    try { const r = await fetch(url); return r.status; } catch (e) { return 'blocked'; }
                }""",
                f"{server.origin}/api/session?token={server.token}",
            )
            assert fetched in (403, "blocked")
            opened = page.evaluate(
                """(url) => new Promise((done) => {
                    const ws = new WebSocket(url);
                    ws.onopen = () => done('open');
                    ws.onerror = () => done('refused');
                })""",
                f"ws://127.0.0.1:{server.port}/ws?token={server.token}",
            )
            assert opened == "refused"  # the server checks the Origin: a token alone is not enough
        # The page's own origin, the right token, and a path that leads out.
        page.goto(server.url)
        status = page.evaluate(
            "async (t) => (await fetch('/api/file?name=../../etc/passwd.pcg', {headers: {'X-PCGC-Token': t}})).status",
            server.token,
        )
        assert status == 403
    finally:
        context.close()


@contextlib.contextmanager
def _other_site() -> Iterator[str]:
    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            body = b"<!doctype html><title>another site</title>"
            self.send_response(200)
            self.send_header("content-type", "text/html")
            self.send_header("content-length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args: object) -> None:
            pass

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    try:
        yield f"http://localhost:{httpd.server_address[1]}/"
    finally:
        httpd.shutdown()
        httpd.server_close()


# ── failure and recovery ─────────────────────────────────────────────────────────────────────


def test_a_lost_connection_is_shown_and_the_page_reconnects(browser, tmp_path):
    (tmp_path / "table.pcg").write_text(TABLE)
    s = Server(tmp_path / "table.pcg")
    page = Page(browser, s.url)
    try:
        page.set_param("leg_height", 1.1)
        s.stop()
        page.until("() => !window.pcgcEditor.connected", timeout=10)
        assert "disconnected" in page.page.locator("#connection").inner_text()
        frames = page.frames()
        s.start()  # the same port and token, as after a restart
        page.until("(n) => window.pcgcEditor.connected && window.pcgcEditor.frames > n", frames, timeout=30)
        # The server forgot everything; the page sent its text and values again.
        assert np.array_equal(page.positions(), evaluator_positions(TABLE, leg_height=1.1))
    finally:
        page.close()
        s.stop()


def test_a_file_changed_on_disk_is_offered_for_reload(browser, tmp_path):
    path = tmp_path / "table.pcg"
    path.write_text(TABLE)
    s = Server(path)
    page = Page(browser, s.url)
    try:
        changed = TABLE.replace("leg_height = 0.72", "leg_height = 1.2")
        path.write_text(changed)  # another editor, git checkout
        page.page.locator("#notice").wait_for(state="visible", timeout=10_000)
        assert "changed on disk" in page.page.locator("#notice").inner_text()
        page.after_frame(lambda: page.page.locator("#notice button", has_text="Reload").click())
        assert page.eval("() => window.pcgcEditor.getText()") == changed
        assert np.array_equal(page.positions(), evaluator_positions(changed))
    finally:
        page.close()
        s.stop()


# ── the embedded model, end to end ───────────────────────────────────────────────────────────


def test_generate_with_the_embedded_model_puts_a_compiling_program_on_screen(browser, tmp_path, llama_python):
    path = tmp_path / "new.pcg"  # a file that does not exist yet: an empty program
    env = {"PROC3D_LLAMA_PYTHON": llama_python, "PCGC_LLM_BASE_URL": ""}
    s = Server(path, env=env)
    page = Page(browser, s.url, ready=False)
    try:
        page.until("() => window.pcgcEditor.connected")
        page.page.fill("#generate-input", "a table with four legs")
        page.page.click("#generate-button")
        # The new file's empty program does not compile: no frame until the model's program does.
        assert page.eval("() => window.pcgcEditor.frames") == 0
        # What the tiny model draws is its own affair (spirals, or a line of bare points, for a table):
        # the test asks for its program, compiled, and that program's frame applied to the view.
        shown = "() => { const e = window.pcgcEditor; return !!(e.lastProgram && e.lastProgram.ok) && e.frames > 0; }"
        page.until(shown, timeout=600)
        text = page.eval("() => window.pcgcEditor.getText()")
        assert text.strip() and page.eval("() => window.pcgcEditor.lastProgram.ok") is True
        check_source(Source(text, "generated.pcg"))  # the model's reply, compiled, is what is shown
        assert page.errors == []
    finally:
        page.close()
        s.stop()


# ── the picture in the README ────────────────────────────────────────────────────────────────


def test_a_screenshot_of_the_editor_with_the_office_chair(browser, tmp_path):
    chair = tmp_path / "office_chair.pcg"
    shutil.copy(ROOT / "examples" / "office_chair.pcg", chair)
    s = Server(chair)
    page = Page(browser, s.url)
    try:
        page.page.wait_for_timeout(300)  # the first frames of the orbit controls' damping
        shot = tmp_path / "editor.png"
        page.page.screenshot(path=str(shot))
        assert shot.stat().st_size > 20_000 and page.errors == []
        (ROOT / "docs" / "images").mkdir(exist_ok=True)
        shutil.copy(shot, ROOT / "docs" / "images" / "editor.png")  # the README shows it
    finally:
        page.close()
        s.stop()


def test_hovering_a_part_or_a_curve_highlights_its_line_and_the_caret_highlights_the_part(browser, tmp_path):
    path = tmp_path / "frame.pcg"
    path.write_text("outline = rectangle(2, 1)\nbox = cube(size=0.4)\nout join(outline, box)\n")
    s = Server(path)
    page = Page(browser, s.url)
    try:
        for point, part, line in (([1.0, 0.5, 0.0], "outline", 1), ([0.0, 0.0, 0.2], "box", 2)):
            at = page.eval("(p) => window.pcgcEditor.screenPoint(p)", point)
            page.page.mouse.move(at["x"], at["y"])
            found = page.until(
                "(want) => { const h = window.pcgcEditor.highlighted(); return h.part === want && h; }", part
            )
            assert found["line"] == line
            assert page.page.locator(".cm-part-line").inner_text().startswith(part)
        page.page.mouse.move(1, 1)  # off the view: the caret's line decides again
        page.eval("() => window.pcgcEditor.goToLine(2)")
        assert page.until("() => window.pcgcEditor.highlighted().part === 'box'")
    finally:
        page.close()
        s.stop()
