"""A loopback OpenAI-compatible server with fixed answers, for `pcgc dataset build`'s caption and
instruct stages: no vision model can be had offline. It checks the shape of every request (the
model, the prompt, the image attached as a PNG of the expected size) and records what it saw, so
the tests can assert on it; a request of the wrong shape is answered 400, as a real server would.

Answers are fixed by what the prompt names: a prompt that mentions a word of `script` gets that
behaviour ("500", "empty", "binary", "slow"), any other gets a caption or an instruction made
from the prompt's own category, the same on every run.
"""

from __future__ import annotations

import base64
import http.server
import json
import re
import struct
import threading
import time
from typing import Any


class Server(http.server.ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, vision_model: str, text_model: str, size: int, script: dict[str, str]) -> None:
        super().__init__(("127.0.0.1", 0), Handler)
        self.vision_model, self.text_model, self.size, self.script = vision_model, text_model, size, script
        self.seen: list[dict[str, Any]] = []
        self.problems: list[str] = []
        self.lock = threading.Lock()
        self.in_flight = 0
        self.most_in_flight = 0
        self.delay = 0.0

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server_address[1]}/v1"

    def start(self) -> Server:
        threading.Thread(target=self.serve_forever, daemon=True).start()
        return self

    def stop(self) -> None:
        self.shutdown()
        self.server_close()


def stream_chat(handler: http.server.BaseHTTPRequestHandler, text: str, tokens: int = 9) -> None:
    """A chat completion of `text` as the OpenAI API streams it: one delta, the stop, the usage."""
    chunks: list[dict[str, Any]] = [
        {"choices": [{"index": 0, "delta": {"role": "assistant", "content": text}, "finish_reason": None}]},
        {"choices": [{"index": 0, "delta": {}, "finish_reason": "stop"}]},
        {"choices": [], "usage": {"prompt_tokens": 100, "completion_tokens": tokens, "total_tokens": 100 + tokens}},
    ]
    handler.send_response(200)
    handler.send_header("Content-Type", "text/event-stream")
    handler.end_headers()
    for c in chunks:
        c |= {"id": "x", "object": "chat.completion.chunk", "created": 0, "model": "fixed"}
        handler.wfile.write(f"data: {json.dumps(c)}\n\n".encode())
    handler.wfile.write(b"data: [DONE]\n\n")


def png_size(data: bytes) -> tuple[int, int] | None:
    if data[:8] != b"\x89PNG\r\n\x1a\n" or data[12:16] != b"IHDR":
        return None
    w, h = struct.unpack(">II", data[16:24])
    return int(w), int(h)


class Handler(http.server.BaseHTTPRequestHandler):
    server: Server

    def do_POST(self) -> None:
        srv = self.server
        with srv.lock:
            srv.in_flight += 1
            srv.most_in_flight = max(srv.most_in_flight, srv.in_flight)
        self.counted = True
        try:
            self._answer(json.loads(self.rfile.read(int(self.headers["Content-Length"]))))
        except (BrokenPipeError, ConnectionResetError):  # the client gave up on a slow answer
            pass
        finally:
            self._uncount()

    def _uncount(self) -> None:
        if self.counted:
            with self.server.lock:
                self.server.in_flight -= 1
            self.counted = False

    def _answer(self, body: dict[str, Any]) -> None:
        srv = self.server
        content = body["messages"][-1]["content"]
        vision = isinstance(content, list)
        problem = self._check(body, content, vision)
        prompt = content[0]["text"] if vision and not problem else content if isinstance(content, str) else ""
        with srv.lock:
            srv.seen.append({"vision": vision, "model": body.get("model"), "prompt": prompt, "problem": problem})
        if problem:
            srv.problems.append(problem)
            return self._send(400, json.dumps({"error": {"message": problem}}).encode(), "application/json")
        time.sleep(srv.delay)
        behaviour = next((b for word, b in srv.script.items() if word in prompt), "")
        if behaviour.isdigit():  # an error status: 500 "the GPU fell over", 403 a refused key, …
            return self._send(int(behaviour), b'{"error": {"message": "the GPU fell over"}}', "application/json")
        if behaviour == "slow":
            self._uncount()  # the client stops waiting after its timeout, so this one is no longer in flight
            time.sleep(5)
        level = next(
            (lv for lv, w in (("short", "at most 12"), ("medium", "20 to 40"), ("long", "50 to")) if w in prompt), ""
        )
        thing = m.group(1) if (m := re.search(r"a (\w+) made of", prompt)) else "shape"
        if behaviour == "empty" or (behaviour == f"empty-{level}"):
            text = ""
        elif behaviour == "binary":
            text = "\x00\x01\x02 ###"
        elif vision:
            text = f"A sturdy {thing} seen from four sides, with clean straight parts."
        else:
            text = f"Please make me a {level} {thing}."
        self._stream(text)

    def _check(self, body: dict[str, Any], content: Any, vision: bool) -> str:
        srv = self.server
        if not vision:
            if body.get("model") != srv.text_model:
                return f"text request for model {body.get('model')!r}"
            return "" if isinstance(content, str) and "Write the request" in content else "not an instruct prompt"
        if body.get("model") != srv.vision_model:
            return f"vision request for model {body.get('model')!r}"
        kinds = [part.get("type") for part in content]
        if kinds != ["text", "image_url"]:
            return f"vision message parts {kinds}"
        if "Describe the shape" not in content[0]["text"]:
            return "no caption prompt"
        url = content[1]["image_url"]["url"]
        if not url.startswith("data:image/png;base64,"):
            return "the image is not a PNG data URL"
        size = png_size(base64.b64decode(url.split(",", 1)[1]))
        if size != (srv.size, srv.size):
            return f"the image is {size}, not {srv.size}×{srv.size}"
        return ""

    def _stream(self, text: str) -> None:
        stream_chat(self, text)

    def _send(self, status: int, data: bytes, kind: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)

    def log_message(self, *args: object) -> None:
        pass
