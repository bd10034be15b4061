"""Does llama.cpp's own grammar engine accept each text under a GBNF grammar?

Runs in the llama environment (tools/llama_env.sh), where llama-cpp-python is installed:
    python tools/gbnf_accepts.py GRAMMAR.gbnf TEXTS.json MODEL.gguf  ->  JSON list, one verdict per text
TEXTS.json is a JSON list of strings; the model gives the vocabulary (proc3d.llm.local.gguf_path).
A verdict is {"ok": bool, "at": chars accepted before the
first refused token}. A grammar that llama.cpp cannot parse prints {"error": ...} and exits 2.

The engine is driven the way a server drives it while decoding: each token of the text (in the
model's own tokenization) must survive the grammar sampler before it is accepted, and the text is
complete when the end-of-generation token is allowed after it.
"""

from __future__ import annotations

import ctypes
import json
import sys
from typing import Any

_QUIET: Any = None


def _quiet(level: int, text: bytes, user_data: Any) -> None:
    return None


def main() -> int:
    import llama_cpp as ll

    with open(sys.argv[1], encoding="utf-8") as fh:
        grammar = fh.read()
    with open(sys.argv[2], encoding="utf-8") as fh:
        texts: list[str] = json.load(fh)
    global _QUIET
    _QUIET = ll.llama_log_callback(_quiet)  # kept alive: llama.cpp calls it for the life of the process
    ll.llama_log_set(_QUIET, ctypes.c_void_p(0))
    params = ll.llama_model_default_params()
    params.vocab_only = True
    model = ll.llama_model_load_from_file(sys.argv[3].encode(), params)
    vocab = ll.llama_model_get_vocab(model)
    eos = ll.llama_vocab_eos(vocab)
    out: list[dict[str, Any]] = []
    for text in texts:
        sampler = ll.llama_sampler_init_grammar(vocab, grammar.encode(), b"root")
        if not sampler:
            print(json.dumps({"error": "llama.cpp could not parse the grammar"}))
            return 2
        data = text.encode()
        buf = (ll.llama_token * (len(data) + 8))()
        n = ll.llama_tokenize(vocab, data, len(data), buf, len(buf), False, False)
        at, ok = 0, True
        for tok in [*buf[:n], eos]:
            cand = (ll.llama_token_data * 1)(ll.llama_token_data(tok, 0.0, 0.0))
            arr = ll.llama_token_data_array(cand, 1, -1, False)
            ll.llama_sampler_apply(sampler, ctypes.byref(arr))
            if cand[0].logit == float("-inf"):
                ok = False
                break
            if tok == eos:
                break
            ll.llama_sampler_accept(sampler, tok)
            piece = ctypes.create_string_buffer(256)
            at += ll.llama_token_to_piece(vocab, tok, piece, 256, 0, False)
        ll.llama_sampler_free(sampler)
        out.append({"ok": ok, "at": at})
    ll.llama_model_free(model)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
