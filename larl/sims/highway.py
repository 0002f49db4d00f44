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
A traffic variant may also clear crashed background vehicles off the road
(``[drivers.highway] clear_crashes``, :class:`larl.sims.highway_road.CrashClearing`); by
default they stay, stopped in their lane, as in stock highway-env.

Traffic variants (:mod:`larl.variants`): the road is built with the variant's lane width and
speed limit; after highway-env's own placement (whose draws :func:`larl.sims.placement.initial_traffic`
replays, and checks here), each background vehicle takes the variant's type (length, width,
comfortable acceleration and deceleration), desired speed (``target_speed``) and IDM/MOBIL
parameters as instance attributes, and, where vehicles are not all 5-m cars, the positions of
larl's size-aware placement. A second deviation applies to sized traffic only: the IDM's standstill
gap is bumper to bumper (:class:`SizedIDM`; stock highway-env keeps 10 m centre to centre, which
puts a car inside a 15-m truck).

Lane index: ``VehicleState.lane`` is the lane of the nearest centre (:func:`larl.state.lane_index`),
as in every adapter (highway-env's own ``lane_index`` lags behind a lane change). A collision's
partner is the crashed vehicle nearest to the ego.
"""

from __future__ import annotations

import math

import numpy as np

from larl.config import HIGHWAY_SPEED_LIMIT, VEHICLE_LENGTH, ScenarioConfig
from larl.scene import Scene
from larl.sims.base import ControlLimits
from larl.sims.placement import highway_placement, vary_traffic
from larl.state import Control, StepResult, TrafficState, VehicleState, lane_index
from larl.variants import HighwayDrivers, TrafficVariant, speed_limit
from larl.vehicle_model import slip_angle

# HighwayDrivers field → highway-env IDMVehicle attribute
IDM_ATTRIBUTES = {"time_wanted": "TIME_WANTED", "delta": "DELTA", "politeness": "POLITENESS",
                  "lane_change_min_acc_gain": "LANE_CHANGE_MIN_ACC_GAIN",
                  "lane_change_max_braking_imposed": "LANE_CHANGE_MAX_BRAKING_IMPOSED"}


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


def _sized_idm_class():
    from highway_env.vehicle.behavior import IDMVehicle

    class SizedIDM(IDMVehicle):
        """highway-env's IDM with a bumper-to-bumper standstill gap for any two lengths (equal to
        the stock gap between two 5-m cars)."""

        def desired_gap(self, ego_vehicle, front_vehicle=None, projected: bool = True) -> float:
            stock = super().desired_gap(ego_vehicle, front_vehicle, projected)
            return stock + (ego_vehicle.LENGTH + front_vehicle.LENGTH) / 2.0 - VEHICLE_LENGTH

    return SizedIDM


def _variant_env_class():
    from highway_env.envs.highway_env import HighwayEnv
    from highway_env.road.lane import LineType, StraightLane
    from highway_env.road.road import Road, RoadNetwork

    class VariantRoadHighwayEnv(HighwayEnv):
        """``HighwayEnv`` whose straight road has ``config["lane_width"]`` [m] lanes limited to
        ``config["speed_limit"]`` [m/s] (stock: 4 m, 30 m/s)."""

        def _create_road(self) -> None:
            lanes, width = self.config["lanes_count"], self.config["lane_width"]
            network = RoadNetwork()
            for lane in range(lanes):
                line_types = [LineType.CONTINUOUS_LINE if lane == 0 else LineType.STRIPED,
                              LineType.CONTINUOUS_LINE if lane == lanes - 1 else LineType.NONE]
                network.add_lane("0", "1", StraightLane([0.0, lane * width], [10_000.0, lane * width], width=width,
                                                        line_types=line_types, speed_limit=self.config["speed_limit"]))
            self.road = Road(network=network, np_random=self.np_random, record_history=self.config["show_trajectories"],
                             neighbour_vehicles_connected_lanes=self.config["neighbour_vehicles_connected_lanes"])

    return VariantRoadHighwayEnv


def driver_settings(variant: TrafficVariant | None) -> dict[str, dict[str, float]]:
    """Each background vehicle type's highway-env IDM/MOBIL attributes that differ from stock, by
    type name (the resolved settings a run records)."""
    drivers = variant.highway if variant is not None and variant.highway is not None else HighwayDrivers()
    common = {attribute: getattr(drivers, name) for name, attribute in IDM_ATTRIBUTES.items()
              if getattr(drivers, name) is not None}
    if drivers.min_gap is not None:
        common["DISTANCE_WANTED"] = drivers.min_gap + VEHICLE_LENGTH  # stock: centre to centre of 5-m cars
    types = variant.vehicle_types if variant is not None else ()
    settings = {}
    for vehicle_type in types or ():
        own = dict(common)
        if vehicle_type.accel is not None:
            own["COMFORT_ACC_MAX"] = vehicle_type.accel
        if vehicle_type.decel is not None:
            own["COMFORT_ACC_MIN"] = -vehicle_type.decel
        settings[vehicle_type.name] = {**own, "LENGTH": vehicle_type.length, "WIDTH": vehicle_type.width}
    return settings or {"car": common}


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
                 vectorised_road: bool = True, stock_reversing: bool = False,
                 variant: TrafficVariant | None = None) -> None:
        from highway_env.envs.highway_env import HighwayEnv
        from highway_env.road.lane import StraightLane

        if variant is not None:
            variant.check_scenario("highway", scenario.lane_width)
        self.scenario = scenario
        self.variant = variant
        self.vectorised_road = vectorised_road
        self.stock_reversing = stock_reversing
        self.clear_crashes = bool(variant is not None and variant.highway and variant.highway.clear_crashes)
        self.limits = ControlLimits.from_limits(control_limits)
        config = highway_env_config(scenario, {
            "type": "ContinuousAction", "acceleration_range": self.limits.accel_range,
            "steering_range": self.limits.steer_range, "longitudinal": True, "lateral": True, "dynamical": False,
            "clip": True})
        stock_road = variant is None and scenario.lane_width == StraightLane.DEFAULT_WIDTH
        if stock_road:
            self.env = HighwayEnv(config=config)
        else:
            self.env = _variant_env_class()(config={**config, "lane_width": scenario.lane_width,
                                                    "speed_limit": speed_limit(variant, HIGHWAY_SPEED_LIMIT)})
        self.drivers = driver_settings(variant)
        self._ids: dict[int, int] = {}

    # ------------------------------------------------------------------ protocol
    def reset(self, seed: int | None = None) -> TrafficState:
        seed = self.scenario.seed if seed is None else seed
        self.env.reset(seed=seed)
        road = self.env.unwrapped.road
        if self.variant is not None:
            self._apply_variant(road, seed)
        from larl.sims.highway_road import ForwardOnlyRoad, ForwardOnlyVectorisedRoad

        # stateless subclasses: the same road, faster methods and no reversing
        road.__class__ = ForwardOnlyVectorisedRoad if self.vectorised_road else ForwardOnlyRoad
        road.ego, road.stock_reversing = self.env.unwrapped.vehicle, self.stock_reversing
        road.clear_crashes = self.clear_crashes
        self._ids = {id(v): i for i, v in enumerate(road.vehicles)}
        return self.state()

    def _apply_variant(self, road, seed: int | None) -> None:
        """Give the background vehicles the variant's types, desired speeds and drivers (and, for
        sized traffic, larl's size-aware positions); the placement replay must match highway-env's."""
        if seed is None:
            raise ValueError("a traffic variant needs a seeded reset (its types and desired speeds derive from it)")
        replay = highway_placement(self.scenario, int(seed), speed_limit(self.variant, HIGHWAY_SPEED_LIMIT))
        placed = vary_traffic(replay, int(seed), self.variant)
        if len(placed) != len(road.vehicles) or any(
                abs(v.position[0] - p.x) > 1e-6 or abs(v.speed - p.speed) > 1e-9
                for v, p in zip(road.vehicles, replay, strict=False)):
            raise RuntimeError(f"larl's placement replay differs from highway-env's for seed {seed}")
        sized = _sized_idm_class() if self.variant.sized else None
        for vehicle, place in zip(road.vehicles[1:], placed[1:], strict=True):
            for attribute, value in self.drivers.get(place.vehicle_type, self.drivers.get("car", {})).items():
                setattr(vehicle, attribute, value)
            vehicle.diagonal = math.hypot(vehicle.LENGTH, vehicle.WIDTH)
            vehicle.target_speed = place.desired_speed
            if sized is not None:
                vehicle.__class__ = sized
        if sized is not None:
            for vehicle, place in zip(road.vehicles, placed, strict=True):
                vehicle.position = np.array([place.x, vehicle.position[1]])
                vehicle.on_state_update()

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
        direction = vehicle.heading + slip_angle(steering)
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
