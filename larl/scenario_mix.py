"""Training on several scenarios at once: one is drawn per episode.

``parse_scenarios("three-lane")`` → the protocol's scenarios; ``"lane-3-density-1.0,lane-3-density-2.0"``
→ those two; a single name → itself. :class:`ScenarioMix` is a Gymnasium environment that draws a
scenario uniformly at every reset and drives a :class:`larl.env.LARLEnv` for it (rebuilt when the
scenario changes: SUMO runs one simulation per process). Its ``info`` carries the drawn
``scenario`` at reset and at every step.
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np

from larl.config import ObservationConfig, get_scenario
from larl.env import LARLEnv, spaces
from larl.protocols import get_protocol, protocol_names


def parse_scenarios(spec: str) -> tuple[str, ...]:
    """Scenario names from a protocol name, a comma-separated list or one name (each checked)."""
    if spec in protocol_names():
        return tuple(name for protocol in get_protocol(spec) for name in protocol.scenarios)
    names = tuple(name.strip() for name in spec.split(",") if name.strip())
    if not names:
        raise ValueError(f"no scenario in {spec!r}")
    for name in names:
        try:
            get_scenario(name)
        except ValueError as error:
            raise ValueError(f"{error}; or a protocol: {', '.join(protocol_names())}") from None
    if len(set(names)) != len(names):
        raise ValueError(f"a scenario is named twice in {spec!r}")
    return names


class ScenarioMix(gym.Env):
    """A LARL environment whose scenario is drawn uniformly from ``scenarios`` at each reset."""

    metadata = {"render_modes": []}

    def __init__(self, scenarios: Sequence[str], **env_kwargs: object) -> None:
        super().__init__()
        if not scenarios:
            raise ValueError("ScenarioMix needs at least one scenario")
        self.scenarios = tuple(scenarios)
        for name in self.scenarios:
            get_scenario(name)
        self.env_kwargs = env_kwargs
        max_vehicles = env_kwargs.get("max_vehicles") or ObservationConfig.max_vehicles
        self.observation_space, self.action_space = spaces(max_vehicles, env_kwargs.get("actions", "lateral"))
        self.env: LARLEnv | None = None
        self.scenario: str | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        name = self.scenarios[int(self.np_random.integers(len(self.scenarios)))]
        if name != self.scenario:
            if self.env is not None:
                self.env.close()
            self.env, self.scenario = LARLEnv(name, **self.env_kwargs), name
        observation, info = self.env.reset(seed=int(self.np_random.integers(2**31 - 1)))
        return observation, {**info, "scenario": name}

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self.env is None:
            raise RuntimeError("call reset() before step()")
        observation, reward, terminated, truncated, info = self.env.step(action)
        return observation, reward, terminated, truncated, {**info, "scenario": self.scenario}

    def close(self) -> None:
        if self.env is not None:
            self.env.close()
            self.env, self.scenario = None, None
