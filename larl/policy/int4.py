"""4-bit weights for the compiled frozen pass (opt-in): SmolLM2's GGUF weights held as shipped.

The bundled checkpoint is de-quantized from Q4_1: every run of 32 input weights of a row is
``w = d·q + m`` with a 4-bit code q ∈ 0..15, a scale d and a minimum m. :func:`grid_codes`
recovers (q, d, m) and accepts a matrix only when the codes reproduce it (relative residual
≤ :data:`GRID_TOLERANCE` of d), so nothing is rounded to a coarser grid; any other matrix (the
original bf16 SmolLM2, a fine-tuned model) keeps its bf16 weights.

The packed form (:func:`pack_int4`) feeds PyTorch's CPU int4 weight-only GEMM, which computes
``x · ((q − 8)·d + z)ᵀ`` with z = m + 8·d, scales and offsets in the activations' dtype (bf16): the
one rounding it adds is d and z to bf16 (``max_error``), the size of rounding the
weights themselves to bf16. Eager, these kernels are slower than oneDNN's bf16 GEMM on short
inputs; compiled by TorchInductor (max-autotune) they become AMX micro-kernels that stream a
quarter of the bytes (:func:`larl.policy.compiled.compile_frozen` with ``bits=4``),
which pays only where memory bandwidth is the limit (``make bench-policy`` times int4, int8 and bf16).
"""

from __future__ import annotations

import torch

GROUP = 32  # Q4_1's block: input weights sharing one scale and minimum
GRID_TOLERANCE = 1e-3  # largest |w − (d·q + m)| / d for a matrix to count as 4-bit


def grid_codes(weight: torch.Tensor, group: int = GROUP) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None:
    """(codes (N, K) int32 in 0..15, scales d (N, K/group), minima m (N, K/group)), fp32, of a
    weight matrix (N, K) whose every group of ``group`` inputs lies on a 4-bit grid; None if it
    does not (or K is not a multiple of ``group``)."""
    n, k = weight.shape
    if k % group:
        return None
    blocks = weight.detach().float().reshape(n, k // group, group)
    low, high = blocks.amin(-1), blocks.amax(-1)
    scale = (high - low) / 15
    step = torch.where(scale > 0, scale, torch.ones_like(scale))[..., None]
    codes = torch.round((blocks - low[..., None]) / step).clamp(0, 15)
    residual = (codes * scale[..., None] + low[..., None] - blocks).abs() / step
    if residual.max() > GRID_TOLERANCE:
        return None
    return codes.to(torch.int32).reshape(n, k), scale, low


def pack_int4(weight: torch.Tensor, dtype: torch.dtype = torch.bfloat16,
              group: int = GROUP) -> tuple[torch.Tensor, torch.Tensor, float] | None:
    """(packed codes (N, K/2) uint8, scales_zeros (K/group, N, 2) = d and z = m + 8·d in ``dtype``,
    max_error) of a 4-bit-grid matrix (N, K), for :func:`int4_linear`; None for one off the grid.
    ``max_error`` is the largest |de-quantized − original| weight, from storing d and z in ``dtype``."""
    grid = grid_codes(weight, group)
    if grid is None:
        return None
    codes, scale, low = grid
    scales_zeros = torch.stack([scale, low + 8 * scale], dim=-1).transpose(0, 1).contiguous().to(dtype)
    d, z = scales_zeros.float().transpose(0, 1).unbind(-1)
    n, k = weight.shape
    restored = ((codes.float().reshape(n, k // group, group) - 8) * d[..., None] + z[..., None]).reshape(n, k)
    packed = torch.ops.aten._convert_weight_to_int4pack_for_cpu(codes, 1)
    return packed, scales_zeros, (restored - weight.float()).abs().max().item()


def int4_linear(x: torch.Tensor, packed: torch.Tensor, scales_zeros: torch.Tensor) -> torch.Tensor:
    """``x`` (…, K) times the packed weight's transpose: (…, N), in ``x``'s dtype."""
    group = x.shape[-1] // scales_zeros.shape[0]
    out = torch.ops.aten._weight_int4pack_mm_for_cpu(x.reshape(-1, x.shape[-1]), packed, group, scales_zeros)
    return out.reshape(*x.shape[:-1], out.shape[-1])
