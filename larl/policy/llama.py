"""A lean re-implementation of the Llama decoder layer (SmolLM2's), for cached, batched inference.

Same arithmetic as ``transformers``' ``LlamaDecoderLayer`` (pre-norm RMSNorm, grouped-query
attention with rotary position embeddings, SwiGLU MLP), with the Q/K/V and gate/up projections
fused into one matmul each and without the framework's per-call overhead. Tests check it
against the Hugging Face forward pass.
"""

from __future__ import annotations

import functools

import torch
import torch.nn.functional as F
from torch import nn

from larl.policy.int4 import int4_linear, pack_int4
from larl.policy.int8 import int8_linear, pack_int8
from larl.policy.weights import DecoderShape

# the fused weight matrices of a layer: name → the Hugging Face projections stacked in it (rows)
MATRICES = {"qkv": ("self_attn.q_proj", "self_attn.k_proj", "self_attn.v_proj"), "o": ("self_attn.o_proj",),
            "gate_up": ("mlp.gate_proj", "mlp.up_proj"), "down": ("mlp.down_proj",)}
# weights held as integer codes (bits → pack, linear): pack(fp32 (N, K), dtype) gives (codes,
# scales, max_error) or None where the matrix does not fit the format; linear(x, codes, scales)
QUANTIZED = {4: (pack_int4, int4_linear), 8: (pack_int8, int8_linear)}
# every parameter of a layer, in registration order (the order of the optimizer state in checkpoints)
PARAMETERS = {"input_norm": ("input_layernorm",), "qkv": MATRICES["qkv"], "o": MATRICES["o"],
              "post_norm": ("post_attention_layernorm",), "gate_up": MATRICES["gate_up"], "down": MATRICES["down"]}


def fused(weights: dict[str, torch.Tensor], prefix: str, sources: tuple[str, ...]) -> torch.Tensor:
    """The tensors ``<prefix><source>.weight`` stacked along their first dimension."""
    return torch.cat([weights[f"{prefix}{source}.weight"] for source in sources])


def rms_norm(x: torch.Tensor, weight: torch.Tensor, eps: float) -> torch.Tensor:
    """Llama's RMSNorm, computed in fp32 and returned in ``x``'s dtype (as Hugging Face's)."""
    return F.rms_norm(x.float(), (x.shape[-1],), None, eps).to(x.dtype) * weight


def rotary_tables(head_dim: int, theta: float, positions: int) -> tuple[torch.Tensor, torch.Tensor]:
    """cos, sin of shape (positions, head_dim), as Hugging Face's default rotary embedding."""
    inv_freq = 1.0 / (theta ** (torch.arange(0, head_dim, 2, dtype=torch.float32) / head_dim))
    freqs = torch.outer(torch.arange(positions, dtype=torch.float32), inv_freq)
    emb = torch.cat([freqs, freqs], dim=-1)
    return emb.cos(), emb.sin()


def apply_rotary(x: torch.Tensor, cos: torch.Tensor, sin: torch.Tensor) -> torch.Tensor:
    """Rotate ``x`` (…, T, d) by the tables (T, d) or (B, 1, T, d)."""
    half = x.shape[-1] // 2
    rotated = torch.cat([-x[..., half:], x[..., :half]], dim=-1)
    return x * cos + rotated * sin


@functools.cache
def packing_supported(dtype: torch.dtype) -> bool:
    """Whether oneDNN can pre-pack ``dtype`` weights on this CPU (its bf16 path needs AVX-512 or
    AVX-NE-CONVERT; an AVX2-only CPU runs plain matmuls instead)."""
    if not torch.backends.mkldnn.is_available():
        return False
    try:
        pack_weight(torch.zeros(8, 8, dtype=dtype), 1)
    except RuntimeError:
        return False
    return True


def pack_weight(weight: torch.Tensor, batch_hint: int) -> torch.Tensor:
    """A weight matrix (N, K) in oneDNN's pre-packed layout, for matmuls of about ``batch_hint`` rows."""
    return torch.ops.mkldnn._reorder_linear_weight(weight.detach(), batch_hint)


def packed_linear(x: torch.Tensor, packed: torch.Tensor) -> torch.Tensor:
    """``x`` (…, K) times the transpose of a :func:`pack_weight` matrix: (…, N)."""
    return torch.ops.mkldnn._linear_pointwise(x, packed, None, "none", [], "")


class LlamaBlock(nn.Module):
    """One decoder layer, its weights copied from a Hugging Face checkpoint's tensors
    (``weights`` by name, ``prefix`` = ``"model.layers.<i>."``)."""

    def __init__(self, weights: dict[str, torch.Tensor], prefix: str, shape: DecoderShape,
                 dtype: torch.dtype) -> None:
        super().__init__()
        self.n_heads, self.n_kv = shape.n_heads, shape.n_kv_heads
        self.head_dim = shape.head_dim
        self.eps = shape.rms_norm_eps
        self.prefix = prefix
        for name, sources in PARAMETERS.items():
            setattr(self, name, nn.Parameter(fused(weights, prefix, sources).to(dtype).clone()))
        self._packed: dict[str, torch.Tensor] = {}
        self._quantized: dict[str, int] = {}  # name → bits of a matrix held as ``<name>_q``, ``<name>_q_scales``

    def pack(self, batch_hint: int = 64) -> bool:
        """Pre-pack the (frozen, inference-only) weights into oneDNN's layout, which runs bf16
        matmuls ~1.3-1.7x faster on CPUs with AMX; returns False where oneDNN cannot pack them."""
        if not (self.qkv.device.type == "cpu" and packing_supported(self.qkv.dtype)):
            return False
        self._packed = {name: pack_weight(getattr(self, name), batch_hint) for name in MATRICES}
        return True

    def unpack(self) -> None:
        """Drop the pre-packed weights (back to plain matmuls)."""
        self._packed = {}

    def hold_quantized(self, weights: dict[str, torch.Tensor], bits: int) -> list[float]:
        """Hold each weight matrix as ``bits``-bit codes (:data:`QUANTIZED`: int4 where its fp32
        original lies on a 4-bit grid, :mod:`larl.policy.int4`; int8 always, :mod:`larl.policy.int8`),
        quantized from its fp32 original (``weights`` by Hugging Face name, as at construction) and
        used by the matmuls instead of its bf16 copy; returns the ``max_error`` of each one held."""
        pack, _ = QUANTIZED[bits]
        errors = []
        for name, sources in MATRICES.items():
            packed = pack(fused(weights, self.prefix, sources), getattr(self, name).dtype)
            if packed is not None:
                self.register_buffer(f"{name}_q", packed[0], persistent=False)
                self.register_buffer(f"{name}_q_scales", packed[1], persistent=False)
                self._quantized[name] = bits
                errors.append(packed[2])
        return errors

    def _linear(self, x: torch.Tensor, name: str) -> torch.Tensor:
        if name in self._quantized:
            _, linear = QUANTIZED[self._quantized[name]]
            return linear(x, getattr(self, f"{name}_q"), getattr(self, f"{name}_q_scales"))
        packed = self._packed.get(name)
        if packed is not None:
            return packed_linear(x, packed)
        return F.linear(x, getattr(self, name))

    @property
    def _sizes(self) -> list[int]:
        return [self.n_heads * self.head_dim, self.n_kv * self.head_dim, self.n_kv * self.head_dim]

    def _heads(self, x: torch.Tensor, n: int) -> torch.Tensor:
        b, t, _ = x.shape
        return x.view(b, t, n, self.head_dim).transpose(1, 2)

    def key_values(self, x: torch.Tensor, cos: torch.Tensor, sin: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Rotated keys and values (B, H_kv, T, d) of hidden states ``x`` (B, T, D)."""
        _, wk, wv = self.qkv.split(self._sizes)
        normed = rms_norm(x, self.input_norm, self.eps)
        k = self._heads(F.linear(normed, wk), self.n_kv)
        v = self._heads(F.linear(normed, wv), self.n_kv)
        return apply_rotary(k, cos, sin), v

    def _finish(self, x: torch.Tensor, attended: torch.Tensor) -> torch.Tensor:
        """Output projection + residual, then the SwiGLU MLP + residual."""
        b, _, t, _ = attended.shape
        x = x + self._linear(attended.transpose(1, 2).reshape(b, t, -1), "o")
        gate, up = self._linear(rms_norm(x, self.post_norm, self.eps), "gate_up").chunk(2, dim=-1)
        return x + self._linear(F.silu(gate) * up, "down")

    def forward(self, x: torch.Tensor, cos: torch.Tensor, sin: torch.Tensor, past: tuple | None = None,
                mask: torch.Tensor | None = None, layout: tuple[torch.Tensor, torch.Tensor] | None = None,
                ) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        """Full layer on ``x`` (B, T, D) after cached ``past`` keys/values (1 or B, H_kv, P, d).

        ``mask`` (T, P + T) is added to the attention scores (0 where a query may attend, −inf
        where not); without it attention is causal with no past. Returns the output and this call's (keys, values).

        With ``layout`` = (rows, slots), ``x`` (1, T, D) packs the tokens of several samples: the
        projections run on the packed tokens, attention per sample — ``rows`` (S, N) are the
        packed tokens of each of S samples (padded), ``slots`` (T,) each token's place in the
        flattened (S·N) layout, ``past`` (S, H_kv, P, d) and ``mask`` (S, 1, N, P + N) per sample.
        """
        q_size, kv_size, _ = self._sizes
        qk, v = self._linear(rms_norm(x, self.input_norm, self.eps), "qkv").split([q_size + kv_size, kv_size], dim=-1)
        qk = apply_rotary(self._heads(qk, self.n_heads + self.n_kv), cos, sin)  # one rotation for q and k
        q, k = qk[:, : self.n_heads], qk[:, self.n_heads:]
        v = self._heads(v, self.n_kv)
        attend_q, attend_k, attend_v = (q, k, v) if layout is None else (
            packed[0][:, layout[0]].transpose(0, 1) for packed in (q, k, v))
        keys, values = attend_k, attend_v
        if past is not None:
            batch = attend_q.shape[0]
            keys = torch.cat([past[0].expand(batch, -1, -1, -1), attend_k], dim=2)
            values = torch.cat([past[1].expand(batch, -1, -1, -1), attend_v], dim=2)
        attended = F.scaled_dot_product_attention(attend_q, keys, values, attn_mask=mask, is_causal=mask is None,
                                                  enable_gqa=True)
        if layout is not None:
            samples, heads, n, d = attended.shape
            attended = attended.transpose(0, 1).reshape(heads, samples * n, d)[:, layout[1]][None]
        return self._finish(x, attended), (k, v)

    def forward_last(self, x_last: torch.Tensor, cos_last: torch.Tensor, sin_last: torch.Tensor,
                     keys: torch.Tensor, values: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """The layer's output for one query token per sample.

        ``x_last`` (B, 1, D) is the hidden state of the token, ``cos_last``/``sin_last``
        (B, 1, 1, d) its rotary tables, ``keys``/``values`` (B, H_kv, S, d) the rotated keys and
        values of every position it may see, ``mask`` (B, 1, 1, S) which of them it attends to.
        """
        wq = self.qkv[: self.n_heads * self.head_dim]
        q = apply_rotary(self._heads(F.linear(rms_norm(x_last, self.input_norm, self.eps), wq), self.n_heads),
                         cos_last, sin_last)
        attended = F.scaled_dot_product_attention(q, keys, values, attn_mask=mask, enable_gqa=True)
        return self._finish(x_last, attended)
