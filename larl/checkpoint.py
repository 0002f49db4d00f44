"""Checkpoints of the LLM actor-critic: only θ_train, θ_P, θ_V (+ optimizer and counters) and the
plain-data config needed to rebuild the policy; the 135M frozen weights come from the model
files. Written atomically, so an interrupted write never replaces a good checkpoint."""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import torch

FORMAT = "larl-checkpoint-v1"


def save_checkpoint(path: str | Path, *, trainable: dict, optimizer: dict | None, num_timesteps: int,
                    config: dict, observation_dim: int) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    torch.save({"format": FORMAT, "trainable": trainable, "optimizer": optimizer, "num_timesteps": num_timesteps,
                "config": config, "observation_dim": observation_dim}, tmp)
    tmp.replace(path)
    return path


def load_checkpoint(path: str | Path) -> dict:
    """Read a checkpoint; a missing, corrupt or foreign file is a clear error."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {path}")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as error:  # torch's own message is about its weights_only default
        raise ValueError(f"{path} is not a readable larl checkpoint (not a torch file of tensors and plain data)"
                         ) from error
    except Exception as error:  # torch raises several types for truncated or non-torch files
        first = str(error).strip().split("\n")[0].split(". ")[0]  # its first sentence
        raise ValueError(f"{path} is not a readable larl checkpoint ({type(error).__name__}: {first})") from error
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"{path} is not a larl checkpoint (expected format {FORMAT!r})")
    return data
