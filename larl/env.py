"""Gymnasium environment: a lateral action → MPC-DCBF planner → one control step of a simulator.

``gymnasium.make("larl/LARL-v0", scenario="lane-4-density-2.0", simulator="highway")``.
``variant``: a traffic variant (:mod:`larl.variants`: a file or an object) for the background
traffic and the road; ``simulator_settings``: the backend's own options
(:func:`larl.sims.make_simulator`, e.g. ``{"config": SumoConfig(lane_change_duration=0.0)}``).
Actions (``actions="lateral"``, default): ``Discrete(3)`` = 0 left change, 1 lane keep, 2 right
change, through the MPC-DCBF planner; ``actions="meta"``: highway-env's five meta-actions through
its low-level controller (:mod:`larl.action_layers`). Observation: the float64
array encoding of the ``TrafficState`` (:func:`larl.state.encode`). Each step returns in
``info`` what the metrics need (see :meth:`LARLEnv.step`), including the neighbours that matter
and, at a collision, the partner's relative geometry (:mod:`larl.step_log`); wall-clock timings of
the last step (planner, QP solve, simulator) are in ``env.last_timing``. Lane changes follow
:mod:`larl.planner.reference` (lane keep continues a change, the opposite action aborts it, and
the planner aborts it when the target lane is blocked); ``info["lateral"]`` counts the step's lateral moves
(:func:`lateral_moves`), which training logs per episode.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

from larl.action_layers import ACTION_LAYERS, Actuation
from larl.config import EnvConfig, ObservationConfig, PlannerConfig, RewardConfig, get_planner_config, get_scenario
from larl.reward import REWARD_CLASSES, Transition, longitudinal_gap_ttc
from larl.scene import Scene
from larl.sims import make_simulator
from larl.state import TrafficState, encode, observation_size
from larl.step_log import collision_geometry, neighbours
from larl.variants import TrafficVariant, load_variant


def spaces(max_vehicles: int = ObservationConfig.max_vehicles,
           actions: str = "lateral") -> tuple[gym.spaces.Box, gym.spaces.Discrete]:
    """(observation space, action space) of a :class:`LARLEnv`, without building a simulator."""
    size = observation_size(max_vehicles)
    n = len(ACTION_LAYERS[actions].names)
    return gym.spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64), gym.spaces.Discrete(n)


def lateral_moves(act: Actuation, too_soon: bool) -> dict[str, int]:
    """A step's lateral moves: a change started (and whether the reward found it ``too_soon`` after the previous
    move: −r_exp), an abort of the change under way, and of those the planner's (a blocked target lane)."""
    return {"started": int(act.started_change), "too_soon": int(too_soon), "aborted": int(act.aborted_change),
            "planner_aborted": int(act.planner_aborted)}


class LARLEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, scenario: str = "lane-3-density-1.0", simulator: str = "highway", reward: str = "larl",
                 planner: str | PlannerConfig = "slack", max_vehicles: int | None = None,
                 reward_config: RewardConfig | None = None, actions: str = "lateral",
                 variant: TrafficVariant | str | Path | None = None, simulator_settings: dict | None = None,
                 **scenario_overrides: object) -> None:
        super().__init__()
        if actions not in ACTION_LAYERS:
            raise ValueError(f"unknown action layer {actions!r}; known: {', '.join(ACTION_LAYERS)}")
        self.variant = load_variant(variant) if isinstance(variant, (str, Path)) else variant
        if self.variant is not None:  # the variant's road: its lane width
            scenario_overrides = {"lane_width": self.variant.road.lane_width, **scenario_overrides}
        planner_config = planner if isinstance(planner, PlannerConfig) else get_planner_config(planner)
        observation = ObservationConfig(**({} if max_vehicles is None else {"max_vehicles": max_vehicles}))
        self.config = EnvConfig(scenario=get_scenario(scenario, **scenario_overrides), simulator=simulator,
                                reward=reward, planner=planner_config, reward_config=reward_config or RewardConfig(),
                                observation=observation)
        scenario_config, cfg = self.config.scenario, self.config.planner
        if not math.isclose(scenario_config.dt, cfg.dt):
            raise ValueError(f"planner Δt {cfg.dt} s differs from the scenario's control step {scenario_config.dt} s")
        self.actions = ACTION_LAYERS[actions](cfg)
        self.sim = make_simulator(simulator, scenario_config, self.actions.limits, self.variant,
                                  **(simulator_settings or {}))
        self.reward = REWARD_CLASSES[reward](self.config.reward_config, scenario_config, cfg.r_roi)
        self.observation_space, self.action_space = spaces(observation.max_vehicles, actions)
        self.state: TrafficState | None = None
        self._steps = 0
        self._prev_accel = 0.0
        self.last_timing: dict[str, float] = {}  # wall times [s] of the last step; kept out of
        # ``info`` so that info stays deterministic for a seed (gymnasium's env checker)
        self.timing_totals = {"planner": 0.0, "simulator": 0.0, "steps": 0}  # [s] since construction

    def _observe(self) -> np.ndarray:
        return encode(self.state, self.config.observation.max_vehicles)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        sim_seed = int(seed) if seed is not None else int(self.np_random.integers(2**31 - 1))
        return self._begin(self.sim.reset(seed=sim_seed)), {"seed": sim_seed}

    def reset_scene(self, scene: Scene) -> tuple[np.ndarray, dict]:
        """Start an episode with exactly ``scene``'s scripted actors (:mod:`larl.scene`)."""
        super().reset(seed=0)
        return self._begin(self.sim.reset_scene(scene)), {"scene": scene.name}

    def _begin(self, state: TrafficState) -> np.ndarray:
        """Start an episode at ``state``: fresh reference, planner and counters; its observation."""
        self.state = state
        self.actions.reset(state)
        self.reward.reset()
        self._steps, self._prev_accel = 0, 0.0
        return self._observe()

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            names = ", ".join(f"{i} ({name})" for i, name in enumerate(self.actions.names))
            raise ValueError(f"invalid action {action!r}; expected {names}")
        action = int(action)
        prev = self.state
        start = time.perf_counter()
        act = self.actions(action, prev)
        planned = time.perf_counter()
        result = self.sim.step(act.control)
        self.last_timing = {"planner": planned - start, "simulator": time.perf_counter() - planned,
                            "solve": act.solve_time}
        for part in ("planner", "simulator"):
            self.timing_totals[part] += self.last_timing[part]
        self.timing_totals["steps"] += 1
        self.state = dataclasses.replace(result.state, target_lane=act.target_lane)
        self._steps += 1
        rewards, reward = self.reward(Transition(prev, self.state, result.collision, not result.offroad,
                                                 act.started_change, act.aborted_change))
        ego, dt = self.state.ego, self.config.scenario.dt
        leader = self.state.leader(self.state.lane_of(ego.y))
        gap, ttc = longitudinal_gap_ttc(ego, leader) if leader is not None else (math.inf, math.inf)
        info = {
            "time": self.state.time, "x": ego.x, "y": ego.y, "speed": ego.speed, "vx": ego.vx,
            "heading": ego.heading, "lane": self.state.lane_of(ego.y), "target_lane": act.target_lane,
            "action": action, "acceleration": act.control.acceleration, "steering": act.control.steering,
            "jerk": (act.control.acceleration - self._prev_accel) / dt,
            "leader_gap": gap, "ttc": ttc, "slack_lon": act.slack_lon, "slack_lat": act.slack_lat,
            "planner_status": act.status, "unsolvable": not act.solved,
            "illegal_action": act.illegal, "started_change": act.started_change,
            "aborted_change": act.aborted_change, "planner_aborted": act.planner_aborted,
            "changing": self.state.changing,
            "min_other_speed": min((v.speed for v in self.state.others), default=None),
            "collision": result.collision, "offroad": result.offroad,
            "neighbours": neighbours(self.state),
            "collision_with": collision_geometry(self.state, result.collision_partner) if result.collision else None,
            "control_clipped": bool(result.info.get("control_clipped", False)),
            "rewards": rewards, "lateral": lateral_moves(act, self.reward.too_soon), "plan": act.trajectory,
        }
        self._prev_accel = act.control.acceleration
        terminated = bool(result.collision)
        truncated = self._steps >= self.config.scenario.steps
        return self._observe(), float(reward), terminated, truncated, info

    def close(self) -> None:
        self.sim.close()
