"""The frozen layers' pass compiled with TorchInductor (opt-in: ``--compile``).

The frozen weights become constants of the graph (``freezing``), the elementwise ops (norms,
rotary, SwiGLU, residuals) are fused, the GEMMs autotuned (``max_autotune``) and the kernels
called from generated C++ (``cpp_wrapper``: no Python between the ~600 kernel calls of a pass).
With ``bits`` (8 or 4), each frozen matrix is held as integer codes quantized from the fp32
weights the backbone was built from (:data:`larl.policy.llama.QUANTIZED`): int8
(:mod:`larl.policy.int8`, half the bytes to stream), or int4 where a matrix lies on a 4-bit grid
— all of the bundled SmolLM2's, its GGUF is Q4_1 — (:mod:`larl.policy.int4`, a quarter); without
``bits``, or off the grid, they stay bf16; TorchInductor tunes each GEMM. Two graphs, one sample and
several (the GEMMs on one packed sequence, attention per sample), each dynamic in the token
counts; they cost minutes of compilation in a new process (~1.5 min once TorchInductor's on-disk
cache holds them), so they pay off in long runs only.

These settings hold around each call of the compiled pass only, where TorchInductor compiles it
(first and on any recompilation): nothing else in the process is compiled with them.
"""

from __future__ import annotations

import torch

from larl.policy.backbone import Backbone

COMPILE_TOKENS = 32  # new tokens of the input the compiled pass is tuned on (a decision: ~20-60)


def compile_frozen(backbone: Backbone, bits: int | None = None,
                   weights: dict[str, torch.Tensor] | None = None) -> list[float]:
    """Compile ``backbone``'s frozen pass (the one :meth:`Backbone.frozen_sequences` runs), its
    frozen matrices held as ``bits``-bit codes of ``weights`` where given, and tune it on a
    decision-sized input. Returns the largest weight error (|de-quantized − fp32|) of each
    matrix held as codes."""
    import torch._inductor.config as inductor_config
    import torch.fx.experimental._config as shape_config

    if backbone.frozen_dtype != torch.bfloat16:
        raise ValueError("compile_frozen is for the bf16 frozen layers")
    if bits is not None and weights is None:
        raise ValueError("quantized weights need the fp32 weights to quantize")
    errors = []
    for block in backbone.frozen:
        block.unpack()  # TorchInductor packs the weights itself
        if bits is not None:
            errors += block.hold_quantized(weights, bits)
    compiled = torch.compile(backbone._frozen_pass, mode="max-autotune")

    def frozen_pass(ids, cos, sin, mask, reused, layout):
        """The compiled pass on a packed sequence, told which sizes vary: packed new tokens T,
        per sample reused slots R, new tokens N and keys P + R + N, and (with ``layout``) the
        samples S ≥ 2. Two graphs: one sample (no layout) and several."""
        sized = [(ids, (1,)), (cos, (2,)), (sin, (2,)), (mask, (2, 3)), (reused[0], (3,)), (reused[1], (3,))]
        if layout is not None:
            sized += [(mask, (0,)), (reused[0], (1,)), (reused[1], (1,)), (layout[0], (0, 1)), (layout[1], (0,))]
        for tensor, dims in sized:
            for dim in dims:
                torch._dynamo.mark_dynamic(tensor, dim)
        # the settings of the module docstring; no duck shapes: equal sizes (say R = H_kv) must not
        # become one symbol
        with inductor_config.patch(freezing=True, cpp_wrapper=True), shape_config.patch(use_duck_shape=False):
            return compiled(ids, cos, sin, mask, reused, layout)

    backbone.compiled_pass = frozen_pass
    # compile now, on a decision-sized input: TorchInductor tunes each GEMM for the sizes it
    # first sees (the int8 one, first seen on a batch of hundreds of tokens, would stay an
    # eager kernel ~10x slower on every later decision)
    half = COMPILE_TOKENS // 2
    backbone.frozen_sequences([(0,) * COMPILE_TOKENS])
    backbone.frozen_sequences([(1,) * half, (2,) * half])
    backbone.suffix_cache.clear()
    return errors
