"""Record real exchanges with llama-cpp-python's server for the client's replay tests.

    python tools/record_llm.py            # starts the embedded model's server itself, twice
    -> tests/data/llm/*.json

Each file holds the HTTP exchanges of one client call, as the server sent them (status, headers,
body bytes, the SSE stream included). tests/test_llm_client.py replays them through the openai SDK
with an httpx MockTransport, so the unit tests exercise the real wire format without a server.
Re-record after upgrading llama-cpp-python.
"""

from __future__ import annotations

import base64
import json
import pathlib
import subprocess
import time
from typing import Any

import httpx2

from proc3d.llm import local
from proc3d.llm.client import Client, Endpoint
from proc3d.llm.scoped import Scope, line_grammar

OUT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data" / "llm"
_SKIP_HEADERS = {"date", "server"}  # they change every run; nothing reads them


class Recorder(httpx2.BaseTransport):
    def __init__(self) -> None:
        self.inner = httpx2.HTTPTransport()
        self.exchanges: list[dict[str, Any]] = []

    def handle_request(self, request: httpx2.Request) -> httpx2.Response:
        response = self.inner.handle_request(request)
        body = response.read()
        self.exchanges.append(
            {
                "method": request.method,
                "path": request.url.path,
                "request": json.loads(request.content) if request.content else None,
                "status": response.status_code,
                "headers": {k: v for k, v in response.headers.items() if k.lower() not in _SKIP_HEADERS},
                "body": base64.b64encode(body).decode(),
            }
        )
        return httpx2.Response(response.status_code, headers=response.headers, content=body, request=request)


def record(name: str, endpoint: Endpoint, call: Any) -> None:
    rec = Recorder()
    client = Client(endpoint, http_client=httpx2.Client(transport=rec))
    try:
        call(client)
    except Exception as err:  # the error cases are recorded for what the client makes of them
        print(f"{name}: {type(err).__name__}")
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / f"{name}.json").write_text(json.dumps(rec.exchanges, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"recorded {name}: {len(rec.exchanges)} exchanges")


def with_key_server(key: str) -> tuple[subprocess.Popen[bytes], str]:
    python = local.llama_python()
    port = local._free_port()
    cmd = [python, "-m", "llama_cpp.server", "--model", local.gguf_path(python), "--model_alias", local.MODEL_ALIAS]
    cmd += ["--host", "127.0.0.1", "--port", str(port), "--api_key", key, "--verbose", "False"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(8)
    return proc, f"http://127.0.0.1:{port}/v1"


def main() -> None:
    line = line_grammar(Scope()).gbnf()
    msgs = [{"role": "system", "content": "You write PCG programs."}, {"role": "user", "content": "a cube"}]
    with local.local_server(quiet=True) as ep:
        record("chat_stream", ep, lambda c: c.chat(msgs, 24))
        record(
            "complete_grammar",
            ep,
            lambda c: c.complete("<|im_start|>user\na table<|im_end|>\n<|im_start|>assistant\n", 40, grammar=line),
        )
        # A grammar with no short way out: the answer can only end at the token limit.
        record("complete_cut", ep, lambda c: c.complete("Count:", 5, grammar='root ::= (" " [0-9]){40}'))
        record("models", ep, lambda c: c.models())
    proc, url = with_key_server("right-key")
    try:
        bad = Endpoint(url, local.MODEL_ALIAS, api_key="wrong-key", retries=0)
        record("rejected_key", bad, lambda c: c.chat(msgs, 8))
    finally:
        proc.terminate()
        proc.wait()


if __name__ == "__main__":
    main()
