"""SUMO backend (libsumo): the ego driven by physical ``Control`` inputs among SUMO traffic.

Border conversions (SUMO → larl), all in :meth:`SumoSimulator._vehicle_state` / ``_ego_pose``:

- SUMO's lane 0 is the **rightmost**; larl's lane ``i`` is SUMO's ``lanes − 1 − i``.
- SUMO's y axis points left (north of an eastbound road); larl's points right:
  ``y = y_left − y_sumo`` with ``y_left`` the SUMO y of the leftmost lane's centre.
- ``getPosition`` is the front-bumper centre; larl uses body centres (``± L/2`` along the heading).
- SUMO's angle is navigational (degrees, 0 = north, clockwise): ``heading = radians(angle − 90)``.

The ego is externally controlled: the adapter integrates highway-env's kinematic model
(:func:`larl.vehicle_model.integrate`, ``bicycle-cog``) over each SUMO step (0.05 s: SUMO's clock
counts milliseconds, so highway-env's 1/15 s is not available; 4 Euler sub-steps per Δt instead
of highway-env's 3, which moves a 5-s constant-steering manoeuvre by < 0.3 m), places
the ego with ``moveToXY(keepRoute=2)`` at an explicit angle and sets its speed; SUMO's speed and
lane-change safety for the ego are off, and the background traffic (IDM + LC2013,
:class:`larl.config.SumoConfig`) reacts to it as to any SUMO vehicle. The ego's velocity comes
from the adapter's own state (SUMO's getters are meaningless after ``moveToXY``).

Collisions: SUMO only sees vehicles that overlap within one lane, so after every sub-step the
adapter also tests the ego's body against every nearby vehicle's (:func:`larl.geometry.bodies_overlap`,
highway-env's separating-axis test), besides SUMO's own collision list (``--collision.mingap-factor
0``, action ``warn`` so the simulation keeps running). Off-road = the ego's centre beyond the outer
lane edges (highway-env's ``on_road``). Teleporting is disabled. A collision's partner is the
first vehicle found overlapping the ego (or SUMO's own collision record).

Physics: the ego never drives backwards (its integrated speed is floored at zero after every
sub-step, so a braking command at standstill holds it there; SUMO's own vehicles never reverse);
``VehicleState.lane`` is the lane of the nearest centre for every vehicle, as in every adapter.

Initial traffic is highway-env's exactly (:func:`larl.sims.placement.initial_traffic`): the same
seed gives the same vehicles, lanes and speeds in both simulators; every vehicle is inserted at
t = 0 with insertion checks off, and a reset fails loudly if any is missing. Background vehicles
keep their initial speed as desired speed (highway-env's IDM target speed).

libsumo runs one simulation per process: one ``SumoSimulator`` at a time per process (a second
raises), reloaded between episodes with the episode's ``--seed``; run several in parallel with
processes. Always headless.
"""

from __future__ import annotations

import math
import tempfile
import weakref
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from larl.config import (
    EGO_MAX_ACCELERATION,
    EGO_MAX_DECELERATION,
    HIGHWAY_ENV_MAX_SPEED,
    VEHICLE_LENGTH,
    VEHICLE_WIDTH,
    ScenarioConfig,
    SumoConfig,
)
from larl.geometry import bodies_overlap
from larl.scene import Scene
from larl.sims.base import ControlLimits
from larl.sims.placement import PlacedVehicle, initial_traffic
from larl.sims.sumo_network import NetworkRequest, network_for
from larl.state import Control, StepResult, TrafficState, VehicleState, lane_index
from larl.variants import SumoDrivers, TrafficVariant, speed_limit
from larl.vehicle_model import integrate, slip_angle

EGO_ID = "ego"
EGO_MAX_SPEED = HIGHWAY_ENV_MAX_SPEED  # [m/s] as highway-env's ego

_owner: weakref.ref | None = None  # the SumoSimulator holding this process's libsumo simulation


def _libsumo():
    try:
        import libsumo
    except ImportError as error:  # pragma: no cover - depends on the installation
        raise ImportError("SUMO is not installed: `pip install eclipse-sumo libsumo sumolib` "
                          "(`make setup` does this)") from error
    return libsumo


def _vehicle_row(vid: str, vtype: str, sumo_lane: int, centre_x: float, length: float, speed: float,
                 extra: str = "") -> str:
    """One ``<vehicle>`` departing at t = 0 with its centre at ``centre_x`` [m] (SUMO: front bumper)."""
    return (f'    <vehicle id="{vid}" type="{vtype}" route="r" depart="0" departLane="{sumo_lane}" '
            f'departPos="{centre_x + length / 2.0!r}" departSpeed="{speed!r}"{extra} insertionChecks="none"/>')


def _ego_type() -> str:
    return (f'<vType id="ego" length="{VEHICLE_LENGTH}" width="{VEHICLE_WIDTH}" maxSpeed="{EGO_MAX_SPEED}" '
            f'accel="{EGO_MAX_ACCELERATION}" decel="{EGO_MAX_DECELERATION}" '
            f'emergencyDecel="{EGO_MAX_DECELERATION}" speedDev="0"/>')


def background_types(config: SumoConfig, variant: TrafficVariant | None = None) -> dict[str, dict[str, str]]:
    """Each background vehicle type's SUMO ``vType`` attributes, by type name: the default traffic's
    one type ``background`` (SUMO's IDM with highway-env's IDMVehicle parameters), or a variant's
    types with its drivers' model and parameters (a parameter the variant leaves out keeps
    ``config``'s; ``delta`` only for the models that have it)."""
    drivers = variant.sumo if variant is not None and variant.sumo is not None else SumoDrivers()
    model = drivers.car_follow_model

    def pick(value, default):
        return default if value is None else value

    common = {"carFollowModel": model, "tau": pick(drivers.tau, config.tau),
              "minGap": pick(drivers.min_gap, config.min_gap), "emergencyDecel": config.emergency_decel,
              "sigma": pick(drivers.sigma, config.sigma), "speedDev": 0,
              "laneChangeModel": config.lane_change_model, "maxSpeed": EGO_MAX_SPEED}
    if model in ("IDM", "EIDM"):
        common["delta"] = config.delta
    for key, value in (("actionStepLength", drivers.action_step_length), ("lcAssertive", drivers.lc_assertive),
                       ("lcCooperative", drivers.lc_cooperative), ("lcSpeedGain", drivers.lc_speed_gain),
                       ("lcKeepRight", drivers.lc_keep_right)):
        if value is not None:
            common[key] = value
    if variant is None or not variant.vehicle_types:
        types = {"background": (VEHICLE_LENGTH, VEHICLE_WIDTH, None, None)}
    else:
        types = {f"background-{t.name}": (t.length, t.width, t.accel, t.decel) for t in variant.vehicle_types}
    return {name: {"accel": str(pick(accel, config.accel)), "decel": str(pick(decel, config.decel)),
                   **{k: str(v) for k, v in common.items()}, "length": str(length), "width": str(width)}
            for name, (length, width, accel, decel) in types.items()}


def _vtype(name: str, attributes: dict[str, str]) -> str:
    return f"<vType id={quoteattr(name)} " + " ".join(f"{k}={quoteattr(v)}" for k, v in attributes.items()) + "/>"


def route_xml(traffic: list[PlacedVehicle], lanes: int, config: SumoConfig,
              variant: TrafficVariant | None = None) -> str:
    """The episode's vehicle types and vehicles (ego first), all departing at t = 0; each background
    vehicle's ``speedFactor`` is its desired speed over the lane's speed limit (SUMO refuses a
    departure above it: a vehicle that wants to be slower than it starts departs at its initial
    speed's factor, and :meth:`SumoSimulator.reset` lowers it after insertion)."""
    types = background_types(config, variant)
    limit = speed_limit(variant, config.lane_speed_limit)
    route = f'<route id="r" edges={quoteattr(config.edge_id)}/>'
    rows = ["<routes>", *(f"    {_vtype(name, a)}" for name, a in types.items()), f"    {_ego_type()}", f"    {route}"]
    for index, vehicle in enumerate(traffic):
        if index == 0:
            vid, vtype, speed_factor = EGO_ID, "ego", ""
        else:
            vid, vtype = str(index), "background" if "background" in types else f"background-{vehicle.vehicle_type}"
            speed_factor = f' speedFactor="{max(vehicle.desired_speed, vehicle.speed) / limit!r}"'
        rows.append(_vehicle_row(vid, vtype, lanes - 1 - vehicle.lane, vehicle.x, vehicle.length, vehicle.speed,
                                 speed_factor))
    rows.append("</routes>")
    return "\n".join(rows) + "\n"


def scene_route_xml(scene: Scene, config: SumoConfig) -> str:
    """A scene's ego and scripted actors (one vehicle type each, for its size), departing at t = 0."""
    rows = ["<routes>", f"    {_ego_type()}", f'    <route id="r" edges={quoteattr(config.edge_id)}/>']
    for k, actor in enumerate(scene.actors, start=1):
        # speedFactor 2: SUMO refuses a departure above the lane's limit; scripts may exceed it
        rows.append(f'    <vType id="actor{k}" length="{actor.length!r}" width="{actor.width!r}" '
                    f'maxSpeed="{EGO_MAX_SPEED}" speedFactor="2" speedDev="0"/>')
    ego = scene.ego
    rows.append(_vehicle_row(EGO_ID, "ego", scene.lanes - 1 - ego.lane, ego.x, ego.length, ego.speed))
    for k, actor in enumerate(scene.actors, start=1):
        rows.append(_vehicle_row(str(k), f"actor{k}", scene.lanes - 1 - actor.lane, actor.x, actor.length,
                                 actor.speed))
    rows.append("</routes>")
    return "\n".join(rows) + "\n"


def _remove_vehicles(traci) -> None:
    """Vehicles moved by moveToXY survive a load or a close in libsumo's registry and block the next
    episode's vehicles of the same id: remove them (one step)."""
    for vid in traci.vehicle.getIDList():
        traci.vehicle.remove(vid)
    traci.simulationStep()


class SumoSimulator:
    """One SUMO episode at a time; see the module docstring for conventions."""

    def __init__(self, scenario: ScenarioConfig, control_limits: tuple[float, float, float],
                 config: SumoConfig | None = None, variant: TrafficVariant | None = None) -> None:
        self.traci = _libsumo()
        self.scenario = scenario
        self.config = config or SumoConfig()
        self.variant = variant
        if variant is not None:
            variant.check_scenario("sumo", scenario.lane_width)
        self.limits = ControlLimits.from_limits(control_limits)
        self.network = network_for(NetworkRequest(
            scenario.lanes, scenario.lane_width, speed_limit(variant, self.config.lane_speed_limit),
            self.config.road_length, self.config.edge_id))
        self.substeps = round(scenario.dt / self.config.step_length)
        step_ms = self.config.step_length * 1000.0
        exact = math.isclose(self.substeps * self.config.step_length, scenario.dt)
        if not (exact and math.isclose(step_ms, round(step_ms))):
            raise ValueError(f"SUMO step {self.config.step_length} s must be whole milliseconds and divide the "
                             f"control step {scenario.dt} s")
        self._workdir: tempfile.TemporaryDirectory | None = None  # the episode's route file (made on reset)
        self._running = False
        self._ego = np.zeros(4)  # (x, y, v, ψ) in larl's axes
        self._steering = 0.0
        self._time_origin = 0.0
        self._y_left = 0.0
        self._scene: Scene | None = None  # the scripted scene of this episode (None: random traffic)

    # ------------------------------------------------------------------ protocol
    def reset(self, seed: int | None = None) -> TrafficState:
        seed = self.scenario.seed if seed is None else seed
        if seed is None:
            seed = int(np.random.SeedSequence().entropy % (2**31 - 1))
        traffic = initial_traffic(self.scenario, int(seed), self.variant)
        self._scene = None
        self._write_routes(route_xml(traffic, self.scenario.lanes, self.config, self.variant))
        ego = traffic[0]
        state = self._start_episode(int(seed), len(traffic), (ego.x, ego.lane, ego.speed))
        limit = self.traci.lane.getMaxSpeed(f"{self.config.edge_id}_0")
        for index, vehicle in enumerate(traffic[1:], start=1):
            if vehicle.desired_speed < vehicle.speed:  # departed at its initial speed's factor (route_xml)
                self.traci.vehicle.setSpeedFactor(str(index), vehicle.desired_speed / limit)
        return state

    def reset_scene(self, scene: Scene) -> TrafficState:
        """Start an episode with exactly ``scene``'s actors, moved along their scripts."""
        if scene.lanes != self.scenario.lanes or not math.isclose(scene.lane_width, self.scenario.lane_width):
            raise ValueError(f"scene {scene.name!r} needs {scene.lanes} lanes of {scene.lane_width} m; this SUMO "
                             f"simulator runs {self.scenario.lanes} of {self.scenario.lane_width} m")
        self._scene = scene
        self._write_routes(scene_route_xml(scene, self.config))
        state = self._start_episode(0, 1 + len(scene.actors), (scene.ego.x, scene.ego.lane, scene.ego.speed))
        for k in range(1, 1 + len(scene.actors)):
            self.traci.vehicle.setSpeedMode(str(k), 0)
            self.traci.vehicle.setLaneChangeMode(str(k), 0)
        self._place_actors(0.0)
        return state

    def _start_episode(self, seed: int, vehicles: int, ego: tuple[float, int, float]) -> TrafficState:
        """Load the written routes, check every vehicle is in, and take the ego (x [m], lane, speed)."""
        args = ["-n", str(self.network), "-r", str(self._routes()), "--seed", str(seed),
                "--step-length", repr(self.config.step_length),
                "--collision.mingap-factor", "0", "--collision.action", "warn", "--collision.check-junctions", "true",
                "--time-to-teleport", "-1", "--lanechange.duration", repr(self.config.lane_change_duration),
                "--no-step-log", "true", "--no-warnings", "true", "--duration-log.disable", "true",
                *self.config.extra_args]
        self._start(args)
        traci = self.traci
        traci.simulationStep()  # inserts every vehicle at its depart position
        missing = {EGO_ID, *map(str, range(1, vehicles))} - set(traci.vehicle.getIDList())
        if missing:
            raise RuntimeError(f"SUMO did not insert {len(missing)} of {vehicles} vehicles "
                               f"(e.g. {sorted(missing)[:5]}); the scenario cannot start as placed")
        traci.vehicle.setSpeedMode(EGO_ID, 0)
        traci.vehicle.setLaneChangeMode(EGO_ID, 0)
        self._check_network()
        x, lane, speed = ego
        self._ego = np.array([x, lane * self.scenario.lane_width, speed, 0.0])
        self._steering = 0.0
        self._time_origin = traci.simulation.getTime()
        return self.state()

    def step(self, control: Control) -> StepResult:
        clipped_a, clipped_s, clipped = self.limits.clip(control)
        if not self._running:
            raise RuntimeError("call reset() before step()")
        self._steering = clipped_s
        partner = None
        for _ in range(self.substeps):
            self._ego = integrate("bicycle-cog", self._ego, (clipped_a, clipped_s), self.config.step_length, 1,
                                  VEHICLE_LENGTH)
            self._ego[2] = max(self._ego[2], 0.0)  # braking at standstill holds the ego: it never reverses
            self._place_ego()
            if self._scene is not None:
                self._place_actors(self.traci.simulation.getTime() + self.config.step_length - self._time_origin)
            self.traci.simulationStep()
            if partner is None:
                partner = self._collision_partner()
        state = self.state()
        return StepResult(state=state, collision=partner is not None, offroad=not state.on_road(),
                          info={"control_clipped": clipped},
                          collision_partner=None if partner is None else int(partner))

    def close(self) -> None:
        """Release libsumo for another simulator of this process (reset() starts this one again); idempotent."""
        global _owner
        if self._running:
            _remove_vehicles(self.traci)
            self.traci.close()
            self._running = False
            _owner = None
        if self._workdir is not None:
            self._workdir.cleanup()
            self._workdir = None

    # ------------------------------------------------------------------ libsumo lifecycle
    def _routes(self) -> Path:
        if self._workdir is None:
            self._workdir = tempfile.TemporaryDirectory(prefix="larl-sumo-")
        return Path(self._workdir.name) / "episode.rou.xml"

    def _write_routes(self, xml: str) -> None:
        self._routes().write_text(xml)

    def _start(self, args: list[str]) -> None:
        global _owner
        if self._running:
            _remove_vehicles(self.traci)
            self.traci.load(args)
            return
        holder = _owner() if _owner is not None else None
        if holder is not None:
            raise RuntimeError("libsumo runs one simulation per process and another SumoSimulator holds it; "
                               "close() that one first, or run this one in another process")
        if _owner is not None:  # its holder was garbage-collected without close()
            _remove_vehicles(self.traci)
            self.traci.close()
        self.traci.start(["sumo", *args])
        self._running = True
        _owner = weakref.ref(self)

    def _check_network(self) -> None:
        lanes = self.traci.edge.getLaneNumber(self.config.edge_id)
        width = self.traci.lane.getWidth(f"{self.config.edge_id}_0")
        if lanes != self.scenario.lanes or not math.isclose(width, self.scenario.lane_width):
            raise ValueError(f"{self.network.name} has {lanes} lanes of {width} m; scenario "
                             f"{self.scenario.name!r} needs {self.scenario.lanes} of {self.scenario.lane_width} m")
        self._y_left = self.traci.lane.getShape(f"{self.config.edge_id}_{lanes - 1}")[0][1]

    # ------------------------------------------------------------------ conversion
    def _place_ego(self) -> None:
        x, y, speed, heading = self._ego
        half = VEHICLE_LENGTH / 2.0
        front_x, front_y = x + half * math.cos(heading), y + half * math.sin(heading)
        self.traci.vehicle.setSpeed(EGO_ID, float(speed))
        self.traci.vehicle.moveToXY(EGO_ID, "", -1, front_x, self._y_left - front_y, math.degrees(heading) + 90.0,
                                    keepRoute=2)

    def _place_actors(self, t: float) -> None:
        """Move the scene's scripted actors to their poses at scene time ``t`` [s]."""
        for k, motion in enumerate(self._scene.motions, start=1):
            x, y, vx, vy, heading = motion.at(t)
            half = self._scene.actors[k - 1].length / 2.0
            front_x, front_y = x + half * math.cos(heading), y + half * math.sin(heading)
            self.traci.vehicle.setSpeed(str(k), math.hypot(vx, vy))
            self.traci.vehicle.moveToXY(str(k), "", -1, front_x, self._y_left - front_y, math.degrees(heading) + 90.0,
                                        keepRoute=2)

    def _ego_state(self) -> VehicleState:
        x, y, speed, heading = (float(v) for v in self._ego)
        direction = heading + slip_angle(self._steering)
        lane = lane_index(y, self.scenario.lane_width, self.scenario.lanes)
        return VehicleState(x=x, y=y, vx=speed * math.cos(direction), vy=speed * math.sin(direction),
                            heading=heading, lane=lane, length=VEHICLE_LENGTH, width=VEHICLE_WIDTH, id=0)

    def _vehicle_state(self, vid: str) -> VehicleState:
        vehicle = self.traci.vehicle
        front_x, front_y = vehicle.getPosition(vid)
        heading = math.radians(vehicle.getAngle(vid) - 90.0)
        length, speed = vehicle.getLength(vid), vehicle.getSpeed(vid)
        x = front_x - length / 2.0 * math.cos(heading)
        y = (self._y_left - front_y) - length / 2.0 * math.sin(heading)
        return VehicleState(x=x, y=y, vx=speed * math.cos(heading), vy=speed * math.sin(heading), heading=heading,
                            lane=lane_index(y, self.scenario.lane_width, self.scenario.lanes), length=length,
                            width=vehicle.getWidth(vid), id=int(vid))

    def _others(self) -> tuple[VehicleState, ...]:
        return tuple(self._vehicle_state(vid) for vid in self.traci.vehicle.getIDList() if vid != EGO_ID)

    def _collision_partner(self) -> str | None:
        """The id of a vehicle the ego collides with after this SUMO step, or None."""
        for collision in self.traci.simulation.getCollisions():
            if EGO_ID in (collision.collider, collision.victim):
                return collision.victim if collision.collider == EGO_ID else collision.collider
        ego = self._ego_state()
        for vid in self.traci.vehicle.getIDList():
            if vid == EGO_ID:
                continue
            # a front bumper farther than both lengths cannot belong to a body overlapping the ego's
            reach = VEHICLE_LENGTH + self.traci.vehicle.getLength(vid)
            front_x, front_y = self.traci.vehicle.getPosition(vid)
            if abs(front_x - ego.x) < reach and abs(self._y_left - front_y - ego.y) < reach:
                if bodies_overlap(ego, self._vehicle_state(vid)):
                    return vid
        return None

    def state(self) -> TrafficState:
        """The current scene as a ``TrafficState`` (target lane = the ego's lane)."""
        ego = self._ego_state()
        return TrafficState(ego=ego, others=self._others(), lanes=self.scenario.lanes,
                            lane_width=self.scenario.lane_width,
                            time=float(self.traci.simulation.getTime() - self._time_origin), target_lane=ego.lane)
