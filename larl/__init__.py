"""larl: LA-RL (language action-guided RL with an MPC-DCBF safety layer) for highway driving."""

from __future__ import annotations

__version__ = "0.1.0"

ENV_ID = "larl/LARL-v0"


def register() -> None:
    """Register the gymnasium id ``larl/LARL-v0``; safe to call more than once."""
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="larl.env:LARLEnv")


register()
