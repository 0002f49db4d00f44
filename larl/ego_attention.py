"""The ego-attention feature extractor of the "PPO (Attention)" baseline (Leurent & Mercat 2019, as
highway-env's ``scripts/sb3_highway_ppo_transformer.py`` sets it up for Stable-Baselines3).

Input: a Kinematics observation (entities × features, the ego's row first, ``presence`` first).
Each entity is embedded by an MLP (``embedding`` sizes, ReLU; the ego by its own MLP); the ego's
embedding queries every entity's (itself included) in ``heads`` heads of scaled dot-product
attention, absent entities (presence < 0.5) masked out; the heads' values are combined by a linear
map and averaged with the ego's embedding. Output: ``feature_size`` features.
"""

from __future__ import annotations

import math

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn


def _mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for size_in, size_out in zip(sizes[:-1], sizes[1:], strict=True):
        layers += [nn.Linear(size_in, size_out), nn.ReLU()]
    return nn.Sequential(*layers)


class EgoAttentionExtractor(BaseFeaturesExtractor):
    def __init__(self, observation_space: gym.spaces.Box, embedding: tuple[int, ...] = (64, 64), heads: int = 2,
                 presence_index: int = 0) -> None:
        feature_size = embedding[-1]
        super().__init__(observation_space, features_dim=feature_size)
        if feature_size % heads:
            raise ValueError(f"{feature_size} features do not split into {heads} heads")
        features = observation_space.shape[-1]
        self.heads, self.presence_index = heads, presence_index
        self.ego_embedding = _mlp([features, *embedding])
        self.embedding = _mlp([features, *embedding])
        self.key = nn.Linear(feature_size, feature_size, bias=False)
        self.value = nn.Linear(feature_size, feature_size, bias=False)
        self.query = nn.Linear(feature_size, feature_size, bias=False)
        self.combine = nn.Linear(feature_size, feature_size, bias=False)

    def attention(self, observations: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(features (B, F), attention weights (B, heads, entities))."""
        x = observations.float()
        b, n, _ = x.shape
        ego = self.ego_embedding(x[:, :1])  # (B, 1, F)
        entities = torch.cat([ego, self.embedding(x[:, 1:])], dim=1)  # (B, N, F)
        per_head = entities.shape[-1] // self.heads

        def split(t: torch.Tensor) -> torch.Tensor:  # (B, k, F) → (B, heads, k, F/heads)
            return t.view(b, -1, self.heads, per_head).transpose(1, 2)

        keys, values, query = split(self.key(entities)), split(self.value(entities)), split(self.query(ego))
        scores = query @ keys.transpose(-2, -1) / math.sqrt(per_head)  # (B, heads, 1, N)
        absent = (x[:, :, self.presence_index] < 0.5)[:, None, None, :]
        weights = torch.softmax(scores.masked_fill(absent, -1e9), dim=-1)
        mixed = (weights @ values).transpose(1, 2).reshape(b, -1)  # (B, F)
        return (self.combine(mixed) + ego[:, 0]) / 2, weights[:, :, 0]

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return self.attention(observations)[0]
