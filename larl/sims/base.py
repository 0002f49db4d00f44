"""The protocol every simulator backend implements."""

from __future__ import annotations

from typing import Protocol

from larl.config import ScenarioConfig
from larl.state import Control, StepResult, TrafficState


class Simulator(Protocol):
    """A traffic simulator that drives one ego vehicle by ``Control`` for one step Δt at a time."""

    scenario: ScenarioConfig

    def reset(self, seed: int | None = None) -> TrafficState:
        """Start a new episode and return its first state."""

    def step(self, control: Control) -> StepResult:
        """Apply ``control`` for one control step Δt = 1/policy_frequency and report the outcome."""

    def close(self) -> None:
        """Release the simulator; idempotent."""
