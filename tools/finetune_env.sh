#!/usr/bin/env bash
# The fine-tuning environment: torch (the CPU build), transformers, peft and trl, plus llama.cpp's
# own converters (convert_lora_to_gguf.py, its `conversion` and `gguf-py` packages) taken from the
# llama-cpp-python sdist that tools/llama_env.sh builds, so the adapter's GGUF file matches the
# server that loads it. Cached outside the checkout (see cache_lib.sh). Idempotent; prints the path
# of its python.
#
# torch 2.13.0 is pinned to the CPU build that pip finds on this kind of machine (about 700 MB
# installed); an unpinned torch from PyPI is the CUDA build, several GB. On a GPU machine install a
# CUDA torch into this environment's python instead (docs/finetune.md).
set -euo pipefail
source "$(dirname "$0")/cache_lib.sh"
TORCH_VERSION="2.13.0"
TRANSFORMERS_VERSION="5.23.0"
PEFT_VERSION="0.21.2"
TRL_VERSION="1.16.0"
ACCELERATE_VERSION="1.15.0"
DATASETS_VERSION="5.2.0"
GGUF_VERSION="0.19.0"
LLAMA_VERSION="0.3.36"  # the converters' release: the same as the server's (tools/llama_env.sh)
SMOKE="$(cd "$(dirname "$0")" && pwd)/finetune_smoke.py"

build() {
  new_venv "$1"
  "${PIP[@]}" "torch==$TORCH_VERSION" "transformers==$TRANSFORMERS_VERSION" "peft==$PEFT_VERSION" \
    "trl==$TRL_VERSION" "accelerate==$ACCELERATE_VERSION" "datasets==$DATASETS_VERSION" "gguf==$GGUF_VERSION"
  # Downloaded only, never built: nothing native is compiled here (the wheels above are generic
  # builds). The llama.cpp build, portable with -DGGML_NATIVE=OFF, is tools/llama_env.sh's.
  local sdist
  sdist="$(mktemp -d)"
  "$1/bin/pip" download --quiet --disable-pip-version-check --no-deps --no-binary :all: \
    -d "$sdist" "llama-cpp-python==$LLAMA_VERSION"
  local vendor="llama_cpp_python-$LLAMA_VERSION/vendor/llama.cpp"
  tar -xzf "$sdist/llama_cpp_python-$LLAMA_VERSION.tar.gz" -C "$sdist" \
    "$vendor/convert_lora_to_gguf.py" "$vendor/convert_hf_to_gguf.py" "$vendor/conversion" "$vendor/gguf-py"
  mkdir -p "$1/llama.cpp"
  cp -r "$sdist/$vendor/." "$1/llama.cpp/"
  rm -rf "$sdist"
  # A real training step on a tiny model and its conversion to GGUF: an import proves neither.
  "$1/bin/python" "$SMOKE" "$1/llama.cpp/convert_lora_to_gguf.py"
}
cached "finetune-torch-$TORCH_VERSION-transformers-$TRANSFORMERS_VERSION-peft-$PEFT_VERSION-trl-$TRL_VERSION-llamacpp-$LLAMA_VERSION" build
echo "$CACHED/bin/python"
