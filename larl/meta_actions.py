"""highway-env's meta-actions and low-level controller, simulator-neutral: the action layer of the
paper's RL baselines, which drive without a safety planner.

Actions (highway-env's ``DiscreteMetaAction.ACTIONS_ALL``, in its order): 0 lane left, 1 idle,
2 lane right, 3 faster, 4 slower. :class:`MetaActionController` is a port of highway-env's
``ControlledVehicle`` / ``MDPVehicle`` on a straight road:

- a target lane (lane left/right move it by one, clipped to the road) and a target speed from the
  discrete ``target_speeds`` (faster/slower: the index nearest the *current* speed, ±1);
- speed control a = K_a (v_target − v), K_a = 1/τ_acc;
- steering: lateral position → lateral speed command −K_lat·Δy → heading reference
  asin(v_lat / v) clipped to ±π/4 → heading rate K_ψ (ψ_ref − ψ) → slip angle
  asin(L/2 · ψ̇ / v) → steering atan(2 tan β), clipped to ±max_steering.

Differences from highway-env's own vehicle (measured by ``python -m larl.benchmarks.meta_actions``,
README): highway-env recomputes the control at every simulation frame (15 Hz), this controller once
per control step Δt (5 Hz, held), as larl's simulators take one control per step; and the
simulator bounds the acceleration to the ego's limits, where highway-env leaves it unbounded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from larl.state import Control, TrafficState

META_ACTIONS = ("lane left", "idle", "lane right", "faster", "slower")
LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER = range(5)


@dataclass(frozen=True)
class MetaControllerConfig:
    """highway-env's ControlledVehicle / MDPVehicle constants."""

    tau_acc: float = 0.6  # [s] TAU_ACC
    tau_heading: float = 0.2  # [s] TAU_HEADING
    tau_lateral: float = 0.6  # [s] TAU_LATERAL
    tau_pursuit: float = 0.1  # [s] TAU_PURSUIT = 0.5 · TAU_HEADING
    max_steering: float = math.pi / 3  # [rad] MAX_STEERING_ANGLE
    target_speeds: tuple[float, ...] = (20.0, 25.0, 30.0)  # [m/s] MDPVehicle.DEFAULT_TARGET_SPEEDS
    length: float = 5.0  # [m] Vehicle.LENGTH, in the heading-rate → slip conversion


def _not_zero(x: float, eps: float = 1e-2) -> float:
    """highway-env's ``utils.not_zero``."""
    if abs(x) > eps:
        return x
    return eps if x >= 0 else -eps


def _wrap_to_pi(x: float) -> float:
    return ((x + math.pi) % (2 * math.pi)) - math.pi


def speed_index(speed: float, speeds: tuple[float, ...]) -> int:
    """MDPVehicle.speed_to_index: the nearest of uniformly spaced ``speeds``."""
    x = (speed - speeds[0]) / (speeds[-1] - speeds[0])
    return int(min(max(round(x * (len(speeds) - 1)), 0), len(speeds) - 1))


def steering_control(state: TrafficState, target_lane: int, config: MetaControllerConfig) -> float:
    """ControlledVehicle.steering_control toward the centre of ``target_lane`` (straight lanes)."""
    ego = state.ego
    speed = ego.speed
    lateral_speed = -(1.0 / config.tau_lateral) * (ego.y - state.lane_center(target_lane))
    heading_command = math.asin(min(max(lateral_speed / _not_zero(speed), -1.0), 1.0))
    heading_ref = min(max(heading_command, -math.pi / 4), math.pi / 4)  # the lane's heading is 0
    heading_rate = (1.0 / config.tau_heading) * _wrap_to_pi(heading_ref - ego.heading)
    slip = math.asin(min(max(config.length / 2 / _not_zero(speed) * heading_rate, -1.0), 1.0))
    steering = math.atan(2 * math.tan(slip))
    return float(min(max(steering, -config.max_steering), config.max_steering))


class MetaActionController:
    """Target lane and speed across decisions; a :class:`Control` for each."""

    def __init__(self, config: MetaControllerConfig | None = None) -> None:
        self.config = config or MetaControllerConfig()
        self.target_lane = 0
        self.target_speed = self.config.target_speeds[0]

    def reset(self, state: TrafficState) -> None:
        """As MDPVehicle's constructor: the ego's lane, the allowed speed nearest its speed."""
        speeds = self.config.target_speeds
        self.target_lane = state.lane_of(state.ego.y)
        self.target_speed = speeds[speed_index(state.ego.speed, speeds)]

    def act(self, action: int, state: TrafficState) -> Control:
        """Apply meta-action ``action`` in ``state``; the control for the next step."""
        if action not in range(len(META_ACTIONS)):
            raise ValueError(f"invalid meta-action {action!r}; expected 0-4 ({', '.join(META_ACTIONS)})")
        speeds = self.config.target_speeds
        if action in (FASTER, SLOWER):
            index = speed_index(state.ego.speed, speeds) + (1 if action == FASTER else -1)
            self.target_speed = speeds[min(max(index, 0), len(speeds) - 1)]
        elif action in (LANE_LEFT, LANE_RIGHT):
            self.target_lane = min(max(self.target_lane + (-1 if action == LANE_LEFT else 1), 0), state.lanes - 1)
        return self.control(state)

    def control(self, state: TrafficState) -> Control:
        """The speed and steering controllers' output toward the current targets."""
        acceleration = (1.0 / self.config.tau_acc) * (self.target_speed - state.ego.speed)
        return Control(acceleration=acceleration, steering=steering_control(state, self.target_lane, self.config))
