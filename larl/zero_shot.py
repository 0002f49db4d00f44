"""The language model without reinforcement learning: SmolLM2-135M-Instruct answers LA-RL's prompt
zero-shot, through the same planner (the row that shows what PPO adds).

The prompt is LA-RL's (:mod:`larl.prompt`: its Available Actions list "0 = left change, 1 = lane
keep, 2 = right change", and the chat template ends with the assistant's turn). The action is the
most likely of the three action ids as the model's next token: logits = h · E[id] for the final
hidden state h at the prompt's last token and the (tied) embedding rows E of the tokens "0", "1",
"2" — the pretrained weights, every layer, no head. The backbone is the policy's own (prefix cache,
suffix reuse, ``--compile``), with the pretrained top layer.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence

import numpy as np
import torch

from larl.config import ACTION_NAMES
from larl.model_files import model_dir
from larl.policy.actor_critic import LLMFeaturesExtractor, compile_frozen_layers
from larl.policy.weights import load_weights


class ZeroShotDecider:
    name = "llm-zero-shot"

    def __init__(self, observation_space, model: str | None = None, compile: bool = False) -> None:
        self.extractor = LLMFeaturesExtractor(observation_space, model=model)
        self.extractor.requires_grad_(False)
        ids = [self.extractor.tokenizer.encode(str(action)) for action in range(len(ACTION_NAMES))]
        if any(len(i) != 1 for i in ids):
            raise ValueError(f"the model's tokenizer splits an action id into several tokens: {ids}")
        embedding = load_weights(model_dir(model))[1]["model.embed_tokens.weight"]
        self.action_embeddings = embedding[[i[0] for i in ids]].float()  # (3, D): the tied output rows
        if compile:
            compile_frozen_layers(self.extractor)

    def logits(self, observations: np.ndarray) -> torch.Tensor:
        """(B, 3) next-token logits of the action ids "0", "1", "2"."""
        self.extractor.clear_cache()  # every observation is new while driving
        with torch.no_grad():
            features = self.extractor(torch.as_tensor(np.asarray(observations), dtype=torch.float32))
        return features @ self.action_embeddings.T

    def decide(self, observations: np.ndarray, keys: Sequence[Hashable] | None = None) -> np.ndarray:
        return self.logits(observations).argmax(dim=1).numpy()
