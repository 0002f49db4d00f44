"""The plain Hugging Face path the lean backbone (:mod:`larl.policy.backbone`) is checked against: the
whole prompt through ``transformers``' fp32 model, as tests and ``make bench-policy`` use it."""

from __future__ import annotations

import torch

from larl.model_files import model_dir


def load_model(model: str | None = None):
    """The Hugging Face causal LM in fp32 (the policy itself reads the weights with
    :func:`larl.policy.weights.load_weights`)."""
    from transformers import AutoModelForCausalLM

    return AutoModelForCausalLM.from_pretrained(model_dir(model), dtype=torch.float32, local_files_only=True)


def reference_features(hf_model, tokenizer, prompts: list[str]) -> torch.Tensor:
    """Full fp32 forward of each whole prompt through the Hugging Face model: the final hidden state
    (after the final norm) at the last token."""
    features = []
    with torch.no_grad():
        for text in prompts:
            ids = torch.tensor([tokenizer.encode(text)])
            out = hf_model.model(input_ids=ids)
            features.append(out.last_hidden_state[0, -1])
    return torch.stack(features)

