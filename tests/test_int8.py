"""int8 weights (larl.policy.int8): per-row codes round each weight by at most half a step, and
the int8 matmul stays within the stated tolerance of the fp32 one on every matrix of the bundled
SmolLM2 (1.5 % relative; bf16 weights: ~0.3 %)."""

from __future__ import annotations

import torch

from larl.model_files import model_dir
from larl.policy.int8 import CODE_MAX, int8_linear, pack_int8
from larl.policy.llama import MATRICES, fused
from larl.policy.weights import load_weights


def test_codes_span_each_row_and_round_by_at_most_half_a_step():
    generator = torch.Generator().manual_seed(0)
    weight = torch.randn(48, 96, generator=generator) * torch.logspace(-3, 0, 48)[:, None]
    weight[7] = 0  # an all-zero row keeps a usable scale
    codes, scales, max_error = pack_int8(weight)
    assert codes.dtype == torch.int8 and scales.shape == (48,)
    assert (codes.abs().amax(1)[torch.arange(48) != 7] >= CODE_MAX - 1).all()  # each row uses its range
    assert (codes[7] == 0).all()
    step = scales.float()[:, None]
    assert ((codes.float() * step - weight).abs() <= 0.51 * step + 1e-9).all()
    assert max_error == (codes.float() * step - weight).abs().max().item()


def test_int8_matmul_matches_fp32_within_tolerance_on_every_bundled_matrix():
    shape, weights = load_weights(model_dir(None))
    generator = torch.Generator().manual_seed(1)
    for i in range(shape.n_layers):
        for name, sources in MATRICES.items():
            weight = fused(weights, f"model.layers.{i}.", sources)
            x = torch.randn(2, 9, weight.shape[1], generator=generator)
            got = int8_linear(x.bfloat16(), *pack_int8(weight)[:2]).float()
            want = x @ weight.T
            assert got.shape == want.shape
            error = (got - want).norm() / want.norm()
            assert error < 0.015, f"layer {i} {name}: int8 differs from fp32 by {error:.4f} (relative)"
