"""The compiled frozen pass (``--compile``) against the eager one, on a small random Llama, with
int8 weights (``--compile``'s), int4 weights (on a 4-bit grid, as the bundled SmolLM2's) and bf16.

The graph and its dynamic shapes are the same for any size of model, so a 3-layer model checks
them in seconds of compilation instead of minutes; the benchmark times the real one."""

from __future__ import annotations

import pytest
import torch
import torch._inductor.config
import torch.fx.experimental._config

from larl.policy.backbone import Backbone
from larl.policy.compiled import compile_frozen
from tests.conftest import SHAPE, on_grid, small_llama_weights


@pytest.mark.parametrize("bits", [8, 4, None], ids=["int8", "int4", "bf16"])
def test_compiled_frozen_pass_matches_eager_for_batches_and_reuse(bits):
    weights = small_llama_weights()
    if bits == 4:  # as the bundled SmolLM2's (Q4_1): the compiled pass holds them as int4
        weights = {name: on_grid(w) if w.ndim == 2 and "layers" in name else w for name, w in weights.items()}
    eager, compiled = (Backbone(SHAPE, weights, trainable_layers=1, frozen_dtype="bfloat16") for _ in range(2))
    prefix = torch.arange(3, 23)
    for backbone in (eager, compiled):
        backbone.set_prefix(prefix)
    torch._dynamo.utils.counters.clear()
    errors = compile_frozen(compiled, bits, weights)  # compiles its graphs: one sample, several
    # its TorchInductor and shape settings hold for its own graphs only
    assert not torch._inductor.config.freezing and not torch._inductor.config.cpp_wrapper
    assert torch.fx.experimental._config.use_duck_shape
    assert torch._dynamo.utils.counters["stats"]["unique_graphs"] == 2
    assert len(errors) == (0 if bits is None else 4 * compiled.n_frozen)  # every matrix held as codes
    base = (5, 6, 7, 8, 9, 10, 11, 12)
    decisions = [  # batches of suffixes: fresh, sharing a prefix with a cached one, exact repeats, varied lengths
        [base], [base[:5] + (40, 41, 42)], [base, base[:2] + (30,) * 9, (50, 51)], [base[:6] + (33,)],
        [(60,) * 4, base[:5] + (40, 41, 42, 43)],
    ]
    for batch in decisions:
        for got, want in zip(compiled.frozen_sequences(batch), eager.frozen_sequences(batch), strict=True):
            assert got.shape == want.shape
            error = (got.float() - want.float()).norm() / want.float().norm()
            assert error < 0.02, f"compiled differs from eager by {error:.3f} (relative)"
    assert compiled.reused_tokens > 0
    assert torch._dynamo.utils.counters["stats"]["unique_graphs"] == 2  # no more for any batch, any lengths
    if bits == 8:  # training (`larl.train --compile`): the trainable top learns from the compiled frozen output
        sequences = compiled.frozen_sequences([base, base[:3] + (44, 45)])
        padded = torch.nn.utils.rnn.pad_sequence(sequences, batch_first=True)
        compiled.top_forward(padded, torch.tensor([len(q) - 1 for q in sequences])).square().sum().backward()
        assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in compiled.trainable.parameters())
        assert all(p.grad is None for p in compiled.frozen.parameters())
