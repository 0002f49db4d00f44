"""highway-env's observations built from a :class:`larl.state.TrafficState`, for agents that drive
in either simulator.

:func:`kinematics` is highway-env's ``KinematicObservation`` (``"type": "Kinematics"``): a
``(vehicles_count, features)`` array, the ego's row first (absolute), then the nearest vehicles
within ``PERCEPTION_DISTANCE`` (relative to the ego unless ``absolute``), those more than two
vehicle lengths behind left out unless ``see_behind``, sorted by longitudinal distance, features
mapped from ``features_range`` to [−1, 1] and clipped, missing rows zero. The defaults are
highway-v0's; ``tests/test_observations.py`` checks equality with highway-env's own on its states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from larl.config import HIGHWAY_ENV_MAX_SPEED
from larl.state import TrafficState, VehicleState

MAX_SPEED = HIGHWAY_ENV_MAX_SPEED  # [m/s] its normalisation ranges derive from it
PERCEPTION_DISTANCE = 5.0 * MAX_SPEED  # [m] highway-env's AbstractEnv.PERCEPTION_DISTANCE
OBSERVER_LENGTH = 5.0  # [m] Vehicle.LENGTH: "behind" is farther back than two of these
NORMALISATION_LANE_WIDTH = 4.0  # [m] AbstractLane.DEFAULT_WIDTH, which highway-env's y range uses
FEATURES = ("presence", "x", "y", "vx", "vy", "heading", "cos_h", "sin_h")


@dataclass(frozen=True)
class KinematicsConfig:
    """The options of highway-env's ``KinematicObservation`` that larl supports (its defaults)."""

    features: tuple[str, ...] = ("presence", "x", "y", "vx", "vy")
    vehicles_count: int = 5
    features_range: dict[str, tuple[float, float]] | None = field(default=None, hash=False)  # None: highway-env's
    absolute: bool = False
    normalize: bool = True
    clip: bool = True
    see_behind: bool = False

    def __post_init__(self) -> None:
        unknown = [f for f in self.features if f not in FEATURES]
        if unknown:
            raise ValueError(f"unsupported Kinematics feature(s) {unknown}; supported: {', '.join(FEATURES)}")
        if self.vehicles_count < 1:
            raise ValueError(f"vehicles_count must be >= 1, got {self.vehicles_count}")

    def ranges(self, lanes: int) -> dict[str, tuple[float, float]]:
        """[min, max] per normalised feature: the given ones, else highway-env's defaults."""
        if self.features_range is not None:
            return dict(self.features_range)
        half_width = NORMALISATION_LANE_WIDTH * lanes
        return {"x": (-PERCEPTION_DISTANCE, PERCEPTION_DISTANCE), "y": (-half_width, half_width),
                "vx": (-2 * MAX_SPEED, 2 * MAX_SPEED), "vy": (-2 * MAX_SPEED, 2 * MAX_SPEED)}


def _row(v: VehicleState, origin: dict[str, float] | None = None) -> dict[str, float]:
    """highway-env's ``Vehicle.to_dict`` (relative to ``origin``, another vehicle's row): its velocity
    is the speed along the heading (the state's vx, vy are along the direction of motion, which the
    slip angle turns from the heading)."""
    cos_h, sin_h = math.cos(v.heading), math.sin(v.heading)
    row = {"presence": 1.0, "x": v.x, "y": v.y, "vx": v.speed * cos_h, "vy": v.speed * sin_h, "heading": v.heading,
           "cos_h": cos_h, "sin_h": sin_h}
    if origin is not None:
        for key in ("x", "y", "vx", "vy"):
            row[key] -= origin[key]
    return row


def kinematics(state: TrafficState, config: KinematicsConfig | None = None) -> np.ndarray:
    """highway-env's Kinematics observation of ``state`` (float32, ``(vehicles_count, features)``)."""
    config = config or KinematicsConfig()
    ego = state.ego
    close = [v for v in state.others
             if math.hypot(v.x - ego.x, v.y - ego.y) < PERCEPTION_DISTANCE
             and (config.see_behind or -2 * OBSERVER_LENGTH < v.x - ego.x)]
    close = sorted(close, key=lambda v: abs(v.x - ego.x))[:config.vehicles_count - 1]  # stable: ties keep order
    ego_row = _row(ego)
    rows = [ego_row] + [_row(v, None if config.absolute else ego_row) for v in close]
    obs = np.array([[row[f] for f in config.features] for row in rows], dtype=np.float64)
    if config.normalize:
        for feature, (low, high) in config.ranges(state.lanes).items():
            if feature in config.features:
                column = config.features.index(feature)
                obs[:, column] = (obs[:, column] - low) * 2.0 / (high - low) - 1.0
                if config.clip:
                    obs[:, column] = np.clip(obs[:, column], -1.0, 1.0)
    padded = np.zeros((config.vehicles_count, len(config.features)))
    padded[:len(obs)] = obs
    return padded.astype(np.float32)
