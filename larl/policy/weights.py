"""The decoder's weights and shape, read straight from a Hugging Face checkpoint directory.

Building the policy needs only ``config.json`` and the ``*.safetensors`` files: reading them with
``safetensors`` takes a fraction of a second, whereas constructing the ``transformers`` model
first (and importing the library) costs seconds at every start. Which directory: :func:`larl.model_files.model_dir`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import torch


@dataclass(frozen=True)
class DecoderShape:
    """The Llama decoder hyper-parameters larl needs (from ``config.json``)."""

    hidden_size: int
    n_layers: int
    n_heads: int
    n_kv_heads: int
    head_dim: int
    rms_norm_eps: float
    rope_theta: float

    @classmethod
    def from_config(cls, config: dict) -> DecoderShape:
        """The shape of a Llama ``config.json``; a feature larl's decoder (:mod:`larl.policy.llama`) does not
        compute (rope scaling, attention or MLP biases, an activation other than SiLU) is an error, so another
        Llama-family model never loads and silently computes something else."""
        rope = config.get("rope_theta") or config.get("rope_parameters", {}).get("rope_theta")
        if config.get("model_type") != "llama" or rope is None:
            raise ValueError(f"expected a Llama-architecture config (SmolLM2), got model_type "
                             f"{config.get('model_type')!r}")
        rope_type = (config.get("rope_parameters") or {}).get("rope_type", "default")
        unsupported = [name for name, present in (
            ("rope_scaling", config.get("rope_scaling") is not None or rope_type != "default"),
            ("attention_bias", bool(config.get("attention_bias"))), ("mlp_bias", bool(config.get("mlp_bias"))),
            (f"hidden_act={config.get('hidden_act')}", config.get("hidden_act", "silu") != "silu")) if present]
        if unsupported:
            raise ValueError(f"this Llama config uses what larl's decoder does not compute: {', '.join(unsupported)}")
        return cls(hidden_size=config["hidden_size"], n_layers=config["num_hidden_layers"],
                   n_heads=config["num_attention_heads"], n_kv_heads=config["num_key_value_heads"],
                   head_dim=config.get("head_dim") or config["hidden_size"] // config["num_attention_heads"],
                   rms_norm_eps=config["rms_norm_eps"], rope_theta=float(rope))


def load_weights(directory: Path) -> tuple[DecoderShape, dict[str, torch.Tensor]]:
    """(shape, fp32 tensors by Hugging Face name) of the checkpoint in ``directory``."""
    from safetensors.torch import load_file

    config_file, shards = directory / "config.json", sorted(directory.glob("*.safetensors"))
    if not config_file.is_file() or not shards:
        raise FileNotFoundError(f"{directory} is not a Hugging Face checkpoint (needs config.json and "
                                "*.safetensors weights)")
    shape = DecoderShape.from_config(json.loads(config_file.read_text()))
    weights: dict[str, torch.Tensor] = {}
    for shard in shards:
        weights.update({name: t.float() for name, t in load_file(shard).items()})
    return shape, weights
