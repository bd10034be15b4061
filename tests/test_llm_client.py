"""The LLM client against responses recorded from llama-cpp-python's server (tools/record_llm.py),
replayed through the openai SDK by an httpx MockTransport; and against real sockets for the
failures a recording cannot hold (nothing listening, a server that hangs, a rate limit)."""

from __future__ import annotations

import base64
import http.server
import json
import pathlib
import socket
import threading
import time

import httpx2
import pytest

from proc3d.diagnostics import PCGError
from proc3d.llm.client import Client, Endpoint

CASSETTES = pathlib.Path(__file__).parent / "data" / "llm"


def replay(name: str) -> tuple[httpx2.Client, list[dict]]:
    exchanges = json.loads((CASSETTES / f"{name}.json").read_text())
    sent: list[dict] = []

    def handler(request: httpx2.Request) -> httpx2.Response:
        want = exchanges[len(sent)]
        assert (request.method, request.url.path) == (want["method"], want["path"])
        sent.append(json.loads(request.content) if request.content else {})
        return httpx2.Response(want["status"], headers=want["headers"], content=base64.b64decode(want["body"]))

    return httpx2.Client(transport=httpx2.MockTransport(handler)), sent


def client_for(name: str, **kw: object) -> tuple[Client, list[dict]]:
    http, sent = replay(name)
    endpoint = Endpoint("http://127.0.0.1:1/v1", "smollm2-135m-instruct", grammar=True, retries=0, **kw)  # type: ignore[arg-type]
    return Client(endpoint, http_client=http), sent


def test_chat_stream_is_reassembled_with_progress():
    client, sent = client_for("chat_stream")
    seen: list[int] = []
    client.progress = lambda n, text: seen.append(n)
    c = client.chat([{"role": "user", "content": "a cube"}], 24)
    assert c.text and c.tokens > 0
    assert seen == list(range(1, len(seen) + 1)) and len(seen) >= 2  # one call per streamed piece
    assert sent[0]["stream"] is True and sent[0]["temperature"] == 0 and sent[0]["max_tokens"] == 24


def test_grammar_goes_in_the_request_body_and_is_obeyed():
    client, sent = client_for("complete_grammar")
    c = client.complete("prompt", 40, grammar="root ::= x")
    assert sent[0]["grammar"] == "root ::= x"  # the body field llama.cpp reads
    # The recorded answer was decoded under the empty-scope line grammar: one line, ending the line.
    assert c.text.endswith("\n") and c.text.count("\n") == 1 and not c.cut


def test_no_grammar_field_for_a_server_that_takes_none():
    http, sent = replay("complete_grammar")
    client = Client(Endpoint("http://127.0.0.1:1/v1", "m", grammar=False, retries=0), http_client=http)
    client.complete("prompt", 40, grammar="root ::= x")
    assert "grammar" not in sent[0]


def test_token_limit_cut_is_reported():
    client, _ = client_for("complete_cut")
    c = client.complete("Count:", 5)
    assert c.cut and c.finish_reason == "length" and c.tokens == 5


def test_rejected_key_is_a_diagnostic():
    client, _ = client_for("rejected_key")
    with pytest.raises(PCGError) as err:
        client.chat([{"role": "user", "content": "a cube"}], 8)
    d = err.value.diagnostics[0]
    assert d.code == "PCG601" and "Invalid API key" in d.message and "--api-key" in (d.help or "")


def test_models_are_listed():
    client, _ = client_for("models")
    assert client.models() == ["smollm2-135m-instruct"]


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_no_server():
    client = Client(Endpoint(f"http://127.0.0.1:{_closed_port()}/v1", "m", retries=0))
    with pytest.raises(PCGError) as err:
        client.chat([{"role": "user", "content": "x"}], 4)
    assert err.value.codes == ["PCG600"] and "cannot reach" in err.value.diagnostics[0].message


def test_hanging_server_hits_the_timeout():
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()  # accepts connections, never answers
    port = listener.getsockname()[1]
    client = Client(Endpoint(f"http://127.0.0.1:{port}/v1", "m", timeout=0.5, retries=0))
    start = time.monotonic()
    with pytest.raises(PCGError) as err:
        client.complete("x", 4)
    listener.close()
    assert err.value.codes == ["PCG604"] and "0.5 s" in err.value.diagnostics[0].message
    assert time.monotonic() - start < 10


class _RateLimited(http.server.BaseHTTPRequestHandler):
    hits = 0

    def do_POST(self) -> None:
        type(self).hits += 1
        body = json.dumps({"error": {"message": "Rate limit reached", "type": "rate_limit"}}).encode()
        self.send_response(429)
        self.send_header("Content-Type", "application/json")
        self.send_header("Retry-After", "0")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args: object) -> None:
        pass


def test_rate_limit_is_retried_with_backoff_then_reported():
    # A real HTTP server answering 429: the SDK's retries run over the wire, and are counted.
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _RateLimited)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    _RateLimited.hits = 0
    client = Client(Endpoint(f"http://127.0.0.1:{server.server_address[1]}/v1", "m", retries=2))
    with pytest.raises(PCGError) as err:
        client.chat([{"role": "user", "content": "x"}], 4)
    server.shutdown()
    assert err.value.codes == ["PCG602"] and "Rate limit reached" in err.value.diagnostics[0].message
    assert _RateLimited.hits == 3  # the first try and two retries


def test_endpoint_from_flags_and_environment(monkeypatch):
    for k in (
        "PCGC_LLM_BASE_URL",
        "PCGC_LLM_MODEL",
        "PCGC_LLM_API_KEY",
        "OPENAI_API_KEY",
        "PCGC_LLM_TIMEOUT",
        "PCGC_LLM_GRAMMAR",
    ):
        monkeypatch.delenv(k, raising=False)
    assert Endpoint.from_env() is None  # nothing configured: the embedded model
    monkeypatch.setenv("PCGC_LLM_BASE_URL", "http://localhost:11434/v1/")
    monkeypatch.setenv("PCGC_LLM_MODEL", "qwen2.5-coder")
    monkeypatch.setenv("OPENAI_API_KEY", "sk-env")
    monkeypatch.setenv("PCGC_LLM_TIMEOUT", "7")
    e = Endpoint.from_env()
    assert e is not None and (e.base_url, e.model, e.api_key, e.timeout, e.grammar) == (
        "http://localhost:11434/v1",
        "qwen2.5-coder",
        "sk-env",
        7.0,
        False,
    )
    flags = Endpoint.from_env("http://other/v1", "m2", "sk-flag", 3.0, True)
    assert flags is not None and (flags.base_url, flags.model, flags.api_key, flags.timeout, flags.grammar) == (
        "http://other/v1",
        "m2",
        "sk-flag",
        3.0,
        True,
    )
