"""8-bit weights for the compiled frozen pass (``--compile``'s default): half the bytes of bf16.

A decision's frozen layers run on a few dozen tokens, so their GEMMs stream every weight once and
do little arithmetic with it: on a 2-core CPU they run at the memory's speed (~14 GB/s for the
~200 MB of bf16 weights; ``make bench-policy``). Held as int8, each row of a weight matrix is
``w ≈ s·c`` with one scale s per output row (symmetric, s = max|w| / 127) and codes c ∈ −127..127:
rounding each weight by at most s/2, about the size of rounding it to bf16 (8 significant bits)
for the row's largest weights. TorchInductor (max-autotune) turns :func:`int8_linear` into AMX
micro-kernels that convert the codes to bf16 on the fly and apply s in the epilogue.
"""

from __future__ import annotations

import torch

CODE_MAX = 127  # symmetric codes −127..127 (−128 unused, so that −c is always a code)


def pack_int8(weight: torch.Tensor, dtype: torch.dtype = torch.bfloat16) -> tuple[torch.Tensor, torch.Tensor, float]:
    """(codes (N, K) int8, scales (N,) in ``dtype``, max_error) of a weight matrix (N, K), for
    :func:`int8_linear`; ``max_error`` is the largest |de-quantized − original| weight."""
    weight = weight.detach().float()
    peak = weight.abs().amax(dim=1)
    scales = torch.where(peak > 0, peak / CODE_MAX, torch.ones_like(peak)).to(dtype)
    codes = torch.round(weight / scales.float()[:, None]).clamp(-CODE_MAX, CODE_MAX).to(torch.int8)
    restored = codes.float() * scales.float()[:, None]
    return codes, scales, (restored - weight).abs().max().item()


def int8_linear(x: torch.Tensor, codes: torch.Tensor, scales: torch.Tensor) -> torch.Tensor:
    """``x`` (…, K) times the de-quantized weight's transpose: (…, N), in ``x``'s dtype."""
    out = torch.ops.aten._weight_int8pack_mm(x.reshape(-1, x.shape[-1]), codes, scales)
    return out.reshape(*x.shape[:-1], out.shape[-1])
