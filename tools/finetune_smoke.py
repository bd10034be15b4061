"""The fine-tuning environment's smoke run (tools/finetune_env.sh): a LoRA adapter trained for two
steps on a tiny random Llama, saved by peft, then converted to GGUF by llama.cpp's converter and
read back. Needs no model file and no network. Exits non-zero, saying why, if any of it fails.

    python finetune_smoke.py CONVERT_LORA_TO_GGUF.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile


def main() -> int:
    import torch
    from peft import LoraConfig, get_peft_model
    from transformers import LlamaConfig, LlamaForCausalLM

    torch.manual_seed(0)
    config = LlamaConfig(
        vocab_size=256, hidden_size=64, intermediate_size=128, num_hidden_layers=2,
        num_attention_heads=4, num_key_value_heads=2, max_position_embeddings=128,
    )  # fmt: skip
    config.architectures = ["LlamaForCausalLM"]  # what the converter reads to pick its model class
    model = get_peft_model(LlamaForCausalLM(config), LoraConfig(r=4, lora_alpha=8, target_modules=["q_proj", "v_proj"]))
    optimizer = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=1e-2)
    batch = torch.randint(0, 256, (2, 32))
    losses = []
    for _ in range(2):
        loss = model(input_ids=batch, labels=batch).loss
        loss.backward()
        optimizer.step()
        optimizer.zero_grad()
        losses.append(float(loss.detach()))
    if not all(x == x and x < 100 for x in losses):
        print(f"finetune smoke run FAILED: the loss is {losses}", file=sys.stderr)
        return 1
    with tempfile.TemporaryDirectory() as tmp:
        base, adapter, out = os.path.join(tmp, "base"), os.path.join(tmp, "adapter"), os.path.join(tmp, "a.gguf")
        config.save_pretrained(base)  # the converter reads the base's config only
        model.save_pretrained(adapter)
        run = subprocess.run(
            [sys.executable, sys.argv[1], "--base", base, "--outtype", "f16", "--outfile", out, adapter],
            capture_output=True,
            text=True,
        )
        if run.returncode != 0 or not os.path.isfile(out):
            print(f"finetune smoke run FAILED: the converter said {run.stderr[-1500:]}", file=sys.stderr)
            return 1
        sys.path.insert(0, os.path.join(os.path.dirname(sys.argv[1]), "gguf-py"))
        import gguf

        tensors = len(gguf.GGUFReader(out).tensors)
        if tensors != 2 * 2 * 2:  # 2 layers × (q, v) × (A, B)
            print(f"finetune smoke run FAILED: the adapter's GGUF file holds {tensors} tensors", file=sys.stderr)
            return 1
    print(f"finetune smoke run: loss {losses[0]:.3f} then {losses[1]:.3f}, adapter converted ({tensors} tensors)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
