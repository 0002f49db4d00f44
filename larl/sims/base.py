"""The protocol every simulator backend implements."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from larl.config import ScenarioConfig
from larl.scene import Scene
from larl.state import Control, StepResult, TrafficState


class Simulator(Protocol):
    """A traffic simulator that drives one ego vehicle by ``Control`` for one step Δt at a time."""

    scenario: ScenarioConfig

    def reset(self, seed: int | None = None) -> TrafficState:
        """Start a new episode and return its first state."""

    def reset_scene(self, scene: Scene) -> TrafficState:
        """Start an episode with exactly ``scene``'s actors (:mod:`larl.scene`) and return its first state."""

    def step(self, control: Control) -> StepResult:
        """Apply ``control`` for one control step Δt = 1/policy_frequency and report the outcome."""

    def state(self) -> TrafficState:
        """The current scene (target lane = the ego's lane)."""

    def close(self) -> None:
        """Release the simulator; idempotent."""


@dataclass(frozen=True)
class ControlLimits:
    """The physical input range a backend passes through unchanged (clipping what lies outside)."""

    accel_range: tuple[float, float]  # [m/s²]
    steer_range: tuple[float, float]  # [rad]

    @classmethod
    def from_limits(cls, control_limits: tuple[float, float, float]) -> ControlLimits:
        """From (a_min [m/s²], a_max [m/s²], steer_max [rad]); a clear error for a bad range."""
        a_min, a_max, steer_max = control_limits
        if not (a_min < 0 < a_max and steer_max > 0):
            raise ValueError(f"control limits {control_limits} must satisfy a_min < 0 < a_max, steer_max > 0")
        return cls((float(a_min), float(a_max)), (-float(steer_max), float(steer_max)))

    def clip(self, control: Control) -> tuple[float, float, bool]:
        """(acceleration, steering, whether either was clipped); non-finite inputs are an error."""
        acceleration, steering = float(control.acceleration), float(control.steering)
        if not (math.isfinite(acceleration) and math.isfinite(steering)):
            raise ValueError(f"non-finite control {control}")
        clipped_a = min(max(acceleration, self.accel_range[0]), self.accel_range[1])
        clipped_s = min(max(steering, self.steer_range[0]), self.steer_range[1])
        return clipped_a, clipped_s, (clipped_a, clipped_s) != (acceleration, steering)
