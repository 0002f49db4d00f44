"""highway-env backend: ``highway-v0`` with the ego driven by physical ``Control`` inputs.

highway-env already uses larl's conventions (x along the road, y to the right, lane 0 leftmost,
heading toward +y), so the border conversion is only the velocity: highway-env reports
``speed · (cos ψ, sin ψ)`` while its vehicles actually move along ``ψ + β`` with the slip angle
β = atan(tan δ / 2); larl states carry the true centre velocity.

The ego uses highway-env's ``ContinuousAction`` with its ranges set to the planner's physical
limits; a ``Control`` is mapped to [-1, 1] by the exact inverse of highway-env's ``lmap``, so the
acceleration [m/s²] and steering [rad] reach the vehicle unchanged (tests check to 1e-12).

Each episode's road is a ``VectorisedRoad`` (``larl/sims/highway_road.py``): highway-env's own
dynamics, bit for bit, with its neighbour search and collision checks vectorised
(``vectorised_road=False`` keeps the stock ``Road``; ``make bench-sims`` compares the two).

One documented deviation from stock highway-env: **no vehicle drives backwards**
(:class:`larl.sims.highway_road.ForwardOnly`). Stock highway-env lets speeds fall to −40 m/s, so
IDM vehicles stopped behind a closer leader roll back into the traffic behind them; here a
braking command at standstill holds a vehicle at zero. The ego never reverses;
``stock_reversing=True`` restores highway-env's behaviour for the background vehicles.

Lane index: ``VehicleState.lane`` is the lane of the nearest centre (:func:`larl.state.lane_index`),
as in every adapter (highway-env's own ``lane_index`` lags behind a lane change). A collision's
partner is the crashed vehicle nearest to the ego.
"""

from __future__ import annotations

import math

import numpy as np

from larl.config import ScenarioConfig
from larl.scene import Scene
from larl.sims.base import ControlLimits
from larl.state import Control, StepResult, TrafficState, VehicleState, lane_index


def _scripted_vehicle(road, scene: Scene, k: int):
    """A highway-env ``Vehicle`` that moves along actor ``k``'s script (:class:`larl.scene.ScriptedMotion`)."""
    from highway_env.vehicle.kinematics import Vehicle

    class ScriptedVehicle(Vehicle):
        def __init__(self) -> None:
            start = scene.vehicle_state(k, 0.0)
            super().__init__(road, np.array([start.x, start.y]), start.heading, start.speed)
            self.LENGTH, self.WIDTH = scene.actors[k].length, scene.actors[k].width
            self.diagonal = math.hypot(self.LENGTH, self.WIDTH)
            self.clock = 0.0  # [s] scene time

        def act(self, action=None) -> None:  # scripted: reacts to nothing
            pass

        def step(self, dt: float) -> None:
            self.clock += dt
            x, y, vx, vy, heading = scene.motions[k].at(self.clock)
            self.position = np.array([x, y])
            self.heading, self.speed = heading, math.hypot(vx, vy)
            self.on_state_update()

    return ScriptedVehicle()


def _normalise(value: float, low: float, high: float) -> float:
    """Inverse of highway-env's ``lmap(u, [-1, 1], [low, high])``."""
    return 2.0 * (value - low) / (high - low) - 1.0


def highway_env_config(scenario: ScenarioConfig, action: dict) -> dict:
    """highway-env's ``HighwayEnv`` configuration for ``scenario``, its ego driven by ``action``."""
    return {"lanes_count": scenario.lanes, "vehicles_count": scenario.vehicles_count,
            "vehicles_density": scenario.vehicles_density, "duration": scenario.duration,
            "simulation_frequency": scenario.simulation_frequency, "policy_frequency": scenario.policy_frequency,
            "action": action, "observation": {"type": "Kinematics", "vehicles_count": 1}, "offroad_terminal": False}


class HighwaySimulator:
    """One highway-env episode at a time; see the module docstring for conventions."""

    def __init__(self, scenario: ScenarioConfig, control_limits: tuple[float, float, float],
                 vectorised_road: bool = True, stock_reversing: bool = False) -> None:
        from highway_env.envs.highway_env import HighwayEnv
        from highway_env.road.lane import StraightLane

        if scenario.lane_width != StraightLane.DEFAULT_WIDTH:
            raise ValueError(f"highway-env lanes are {StraightLane.DEFAULT_WIDTH} m wide; "
                             f"scenario asks for {scenario.lane_width} m")
        self.scenario = scenario
        self.vectorised_road = vectorised_road
        self.stock_reversing = stock_reversing
        self.limits = ControlLimits.from_limits(control_limits)
        self.env = HighwayEnv(config=highway_env_config(scenario, {
            "type": "ContinuousAction", "acceleration_range": self.limits.accel_range,
            "steering_range": self.limits.steer_range, "longitudinal": True, "lateral": True, "dynamical": False,
            "clip": True}))
        self._ids: dict[int, int] = {}

    # ------------------------------------------------------------------ protocol
    def reset(self, seed: int | None = None) -> TrafficState:
        self.env.reset(seed=self.scenario.seed if seed is None else seed)
        road = self.env.unwrapped.road
        from larl.sims.highway_road import ForwardOnlyRoad, ForwardOnlyVectorisedRoad

        # stateless subclasses: the same road, faster methods and no reversing
        road.__class__ = ForwardOnlyVectorisedRoad if self.vectorised_road else ForwardOnlyRoad
        road.ego, road.stock_reversing = self.env.unwrapped.vehicle, self.stock_reversing
        self._ids = {id(v): i for i, v in enumerate(road.vehicles)}
        return self.state()

    def reset_scene(self, scene: Scene) -> TrafficState:
        """Start an episode with exactly ``scene``'s actors (highway-env ``Vehicle`` objects that
        follow their scripts and react to nothing) and the ego at its initial state."""
        if scene.lanes != self.scenario.lanes or scene.lane_width != self.scenario.lane_width:
            raise ValueError(f"scene {scene.name!r} needs {scene.lanes} lanes of {scene.lane_width} m; this "
                             f"highway-env simulator runs {self.scenario.lanes} of {self.scenario.lane_width} m")
        self.reset(seed=0)
        env = self.env.unwrapped
        ego = env.vehicle
        ego.position = np.array([scene.ego.x, scene.ego.lane * scene.lane_width], dtype=float)
        ego.heading, ego.speed = 0.0, scene.ego.speed
        ego.on_state_update()
        actors = [_scripted_vehicle(env.road, scene, k) for k in range(len(scene.actors))]
        env.road.vehicles = [ego, *actors]
        self._ids = {id(v): i for i, v in enumerate(env.road.vehicles)}
        return self.state()

    def step(self, control: Control) -> StepResult:
        clipped_a, clipped_s, clipped = self.limits.clip(control)
        action = np.array([_normalise(clipped_a, *self.limits.accel_range),
                           _normalise(clipped_s, *self.limits.steer_range)])
        # AbstractEnv.step() = time update + _simulate() + observation/reward/termination; larl
        # computes its own state and reward, so only the first two run (the Kinematics
        # observation alone costs ~10 ms per step through pandas).
        env = self.env.unwrapped
        env.time += 1.0 / env.config["policy_frequency"]
        env._simulate(action)
        ego = env.vehicle
        partner = None
        if ego.crashed:
            crashed = [v for v in env.road.vehicles if v is not ego and v.crashed]
            nearest = min(crashed, key=lambda v: float(np.linalg.norm(v.position - ego.position)), default=None)
            partner = None if nearest is None else self._ids.get(id(nearest))
        return StepResult(
            state=self.state(),
            collision=bool(ego.crashed),
            offroad=not bool(ego.on_road),
            info={"control_clipped": clipped},
            collision_partner=partner,
        )

    def close(self) -> None:
        self.env.close()

    # ------------------------------------------------------------------ conversion
    def _vehicle_state(self, vehicle) -> VehicleState:
        steering = float(getattr(vehicle, "action", {}).get("steering", 0.0))
        direction = vehicle.heading + math.atan(0.5 * math.tan(steering))
        if id(vehicle) not in self._ids:
            self._ids[id(vehicle)] = len(self._ids)
        return VehicleState(
            x=float(vehicle.position[0]), y=float(vehicle.position[1]),
            vx=float(vehicle.speed * math.cos(direction)), vy=float(vehicle.speed * math.sin(direction)),
            heading=float(vehicle.heading),
            lane=lane_index(float(vehicle.position[1]), self.scenario.lane_width, self.scenario.lanes),
            length=float(vehicle.LENGTH), width=float(vehicle.WIDTH), id=self._ids[id(vehicle)],
        )

    def state(self) -> TrafficState:
        """The current scene as a ``TrafficState`` (target lane = the ego's lane)."""
        env = self.env.unwrapped
        ego = self._vehicle_state(env.vehicle)
        others = tuple(self._vehicle_state(v) for v in env.road.vehicles if v is not env.vehicle)
        return TrafficState(ego=ego, others=others, lanes=self.scenario.lanes,
                            lane_width=self.scenario.lane_width, time=float(env.time), target_lane=ego.lane)
