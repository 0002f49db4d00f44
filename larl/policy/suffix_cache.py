"""Reuse of the frozen layers' work across consecutive decisions.

Consecutive prompts of one driving episode share much of their scenario text: the ego's lane
and speed, and every line before the first number that changed ("ego: lane 3 of 4, 19 m/s" then
"same lane: front 21/..."). Measured on lane-keep episodes, about half of the suffix tokens of
a decision equal the start of the previous one. Under causal attention a token's hidden states
and keys/values depend only on the tokens before it, so those of a shared token prefix can be
taken from the earlier decision instead of being recomputed through the 29 frozen layers.

:class:`SuffixCache` keeps the last few suffixes (token ids, per-layer keys/values, layer-N_f
hidden states) and finds the longest token prefix a new suffix shares with one of them. The
result equals a fresh computation up to floating-point rounding (the reused part was computed
in another chunk of tokens; tested).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class CachedSuffix:
    """One suffix's frozen-layer results: keys and values (L, H_kv, T, d), hidden (T, D)."""

    keys: torch.Tensor
    values: torch.Tensor
    hidden: torch.Tensor


def shared_prefix(a: tuple[int, ...], b: tuple[int, ...]) -> int:
    """Number of leading tokens ``a`` and ``b`` have in common."""
    n, i = min(len(a), len(b)), 0
    while i < n and a[i] == b[i]:
        i += 1
    return i


class SuffixCache:
    """The ``capacity`` most recently used suffixes, by token ids (least recently used evicted)."""

    def __init__(self, capacity: int = 64) -> None:
        if capacity < 0:
            raise ValueError(f"capacity must be ≥ 0, got {capacity}")
        self.capacity = capacity
        self._entries: OrderedDict[tuple[int, ...], CachedSuffix] = OrderedDict()

    def __len__(self) -> int:
        return len(self._entries)

    def clear(self) -> None:
        self._entries.clear()

    def longest_match(self, tokens: tuple[int, ...]) -> tuple[CachedSuffix | None, int]:
        """The cached suffix sharing the longest token prefix with ``tokens``, and that length."""
        best, best_n = None, 0
        for key, entry in self._entries.items():
            n = shared_prefix(key, tokens)
            if n > best_n:
                best, best_n, best_key = entry, n, key
        if best is not None:
            self._entries.move_to_end(best_key)
        return best, best_n

    def add(self, tokens: tuple[int, ...], entry: CachedSuffix) -> None:
        if self.capacity == 0:
            return
        self._entries[tokens] = entry
        self._entries.move_to_end(tokens)
        while len(self._entries) > self.capacity:
            self._entries.popitem(last=False)
