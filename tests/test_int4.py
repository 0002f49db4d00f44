"""int4 weights (larl.policy.int4): the 4-bit grid is recognised exactly, and the int4 matmul
equals the fp32 one within bf16 rounding."""

from __future__ import annotations

import torch

from larl.model_files import model_dir
from larl.policy.int4 import GROUP, grid_codes, int4_linear, pack_int4
from larl.policy.llama import MATRICES, fused
from larl.policy.weights import load_weights
from tests.conftest import on_grid


def test_grid_codes_recover_a_4_bit_matrix_and_reject_others():
    generator = torch.Generator().manual_seed(0)
    weight = torch.randn(48, 96, generator=generator) * 0.05
    snapped = on_grid(weight)
    codes, scale, low = grid_codes(snapped)
    assert codes.min() == 0 and codes.max() == 15
    restored = (codes.float().reshape(48, 3, GROUP) * scale[..., None] + low[..., None]).reshape(48, 96)
    assert torch.allclose(restored, snapped, atol=1e-7)
    assert grid_codes(weight) is None  # off the grid: kept in bf16
    assert grid_codes(snapped[:, :80]) is None  # K not a multiple of the group


def test_int4_matmul_matches_fp32_within_bf16_rounding():
    generator = torch.Generator().manual_seed(1)
    weight = on_grid(torch.randn(64, 128, generator=generator) * 0.05)
    packed, scales_zeros, max_error = pack_int4(weight)
    assert max_error <= weight.abs().max().item() * 2 ** -8  # d and z in bf16: the size of bf16 rounding
    x = torch.randn(5, 7, 128, generator=generator)
    got = int4_linear(x.bfloat16(), packed, scales_zeros).float()
    want = x @ weight.T
    bf16 = (x.bfloat16() @ weight.bfloat16().T).float()
    assert got.shape == want.shape
    error, bf16_error = ((t - want).norm() / want.norm() for t in (got, bf16))
    assert error < 2 * bf16_error + 1e-3, f"int4 {error:.4f} vs bf16 {bf16_error:.4f} (relative)"


def test_the_bundled_smollm2_matrices_are_all_4_bit():
    shape, weights = load_weights(model_dir(None))
    for i in range(shape.n_layers):
        for sources in MATRICES.values():
            assert grid_codes(fused(weights, f"model.layers.{i}.", sources)) is not None, (i, sources)
