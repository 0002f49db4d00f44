"""A simulator-neutral scene: a road and exactly its actors, each with a size, an initial state and
a scripted behaviour over time. Both adapters realise it (``Simulator.reset_scene``); nothing
outside ``larl/sims/`` touches a simulator to place them.

- :class:`SpeedChange` (from ``t`` [s], change speed at ``rate`` [m/s², > 0] toward ``to_speed``
  [m/s]) and :class:`LaneChange` (from ``t``, move laterally at ``lateral_speed`` [m/s, > 0] to the
  centre of ``to_lane``) are the events of a script.
- :class:`Actor`: lane, centre ``x`` [m], speed [m/s], ``length``/``width`` [m], its events, and
  two fields for traffic variants to extend: ``kind`` (a vehicle type's name) and ``driver``
  (today only ``"scripted"``: the actor follows its events and reacts to nothing). A simulator
  that cannot realise a field raises, naming it.
- :class:`Scene`: lanes, lane width [m], speed limit [m/s], duration [s], the ego (an actor
  without events, driven by the planner) and the actors.

:class:`ScriptedMotion` turns an actor's script into its pose at any time (speed integrated on a
1-ms grid; lateral motion piecewise linear, heading along the velocity), the same numbers for
every simulator. Bad input is a ``ValueError`` naming the value, raised when the scene is built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from larl.config import LANE_WIDTH, VEHICLE_LENGTH, VEHICLE_WIDTH
from larl.geometry import bodies_overlap
from larl.state import VehicleState, lane_index

DRIVERS = ("scripted",)  # driver models a scene can ask for (traffic variants add more)
MOTION_STEP = 1e-3  # [s] integration grid of a scripted speed profile


@dataclass(frozen=True)
class SpeedChange:
    t: float  # [s] start
    rate: float  # [m/s²] > 0: how fast the speed moves toward to_speed (braking or accelerating)
    to_speed: float  # [m/s] >= 0

    def __post_init__(self) -> None:
        if not (self.t >= 0 and self.rate > 0 and self.to_speed >= 0):
            raise ValueError(f"speed change needs t >= 0, rate > 0 (its magnitude) and to_speed >= 0: {self}")


@dataclass(frozen=True)
class LaneChange:
    t: float  # [s] start
    to_lane: int
    lateral_speed: float  # [m/s] > 0

    def __post_init__(self) -> None:
        if not (self.t >= 0 and self.lateral_speed > 0):
            raise ValueError(f"lane change needs t >= 0 and lateral_speed > 0: {self}")


@dataclass(frozen=True)
class Actor:
    lane: int
    x: float  # [m] centre
    speed: float  # [m/s]
    length: float = VEHICLE_LENGTH  # [m]
    width: float = VEHICLE_WIDTH  # [m]
    events: tuple[SpeedChange | LaneChange, ...] = ()
    kind: str = "car"
    driver: str = "scripted"

    def __post_init__(self) -> None:
        for name in ("length", "width"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"actor {name} must be a positive length [m], got {value!r}")
        if not (math.isfinite(self.speed) and self.speed >= 0 and math.isfinite(self.x)):
            raise ValueError(f"actor speed must be >= 0 and x finite, got speed={self.speed!r}, x={self.x!r}")
        if self.driver not in DRIVERS:
            raise ValueError(f"unknown driver model {self.driver!r}; known: {', '.join(DRIVERS)}")


@dataclass(frozen=True)
class Scene:
    name: str
    lanes: int
    duration: float  # [s]
    ego: Actor
    actors: tuple[Actor, ...]
    lane_width: float = LANE_WIDTH  # [m]
    speed_limit: float = 30.0  # [m/s]
    motions: tuple[ScriptedMotion, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.ego.events:
            raise ValueError(f"scene {self.name!r}: the ego is driven by the planner and takes no events")
        for k, actor in enumerate((self.ego, *self.actors)):
            lanes = [actor.lane] + [e.to_lane for e in actor.events if isinstance(e, LaneChange)]
            bad = [lane for lane in lanes if not 0 <= lane < self.lanes]
            if bad:
                raise ValueError(f"scene {self.name!r}: actor {k} uses lane {bad[0]}, off the {self.lanes}-lane road")
        object.__setattr__(self, "motions", tuple(ScriptedMotion(a, self.lane_width, self.duration)
                                                  for a in self.actors))
        bodies = [self.vehicle_state(-1, 0.0)] + [self.vehicle_state(k, 0.0) for k in range(len(self.actors))]
        for i, a in enumerate(bodies):
            for b in bodies[i + 1:]:
                if bodies_overlap(a, b):
                    raise ValueError(f"scene {self.name!r}: vehicles {a.id} and {b.id} overlap at t = 0")

    def vehicle_state(self, k: int, t: float) -> VehicleState:
        """Actor ``k`` (−1: the ego at its initial state) at time ``t`` [s]; ids: ego 0, actors 1..n."""
        if k < 0:
            e = self.ego
            return VehicleState(e.x, e.lane * self.lane_width, e.speed, 0.0, 0.0, e.lane, e.length, e.width, 0)
        x, y, vx, vy, heading = self.motions[k].at(t)
        actor = self.actors[k]
        return VehicleState(x, y, vx, vy, heading, lane_index(y, self.lane_width, self.lanes), actor.length,
                            actor.width, k + 1)


class ScriptedMotion:
    """An actor's scripted trajectory: pose (x, y, vx, vy, heading) at any time in [0, duration]."""

    def __init__(self, actor: Actor, lane_width: float, duration: float) -> None:
        times = np.arange(int(math.ceil(duration / MOTION_STEP)) + 2) * MOTION_STEP
        speed = np.empty_like(times)
        changes = sorted((e for e in actor.events if isinstance(e, SpeedChange)), key=lambda e: e.t)
        v, active = actor.speed, None
        for k, t in enumerate(times):
            speed[k] = v  # the speed at t_k; the change active at t_k moves it over [t_k, t_k+1]
            while changes and changes[0].t < t + MOTION_STEP / 2:  # the grid point nearest the event
                active = changes.pop(0)
            if active is not None:
                step = active.rate * MOTION_STEP
                v = min(v + step, active.to_speed) if v < active.to_speed else max(v - step, active.to_speed)
        self.times, self.speed = times, speed
        self.x = actor.x + np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * MOTION_STEP)])
        self.y0 = actor.lane * lane_width
        self.lane_width = lane_width
        self.lane_changes = sorted((e for e in actor.events if isinstance(e, LaneChange)), key=lambda e: e.t)

    def lateral(self, t: float) -> tuple[float, float]:
        """(y [m], vy [m/s]) at ``t``: each lane change moves linearly to its lane's centre."""
        y, vy = self.y0, 0.0
        for change in self.lane_changes:
            if t <= change.t:
                break
            target = change.to_lane * self.lane_width
            reach = abs(target - y) / change.lateral_speed
            direction = math.copysign(1.0, target - y)
            if t < change.t + reach:
                return y + direction * change.lateral_speed * (t - change.t), direction * change.lateral_speed
            y = target
        return y, vy

    def at(self, t: float) -> tuple[float, float, float, float, float]:
        x = float(np.interp(t, self.times, self.x))
        forward = float(np.interp(t, self.times, self.speed))
        y, vy = self.lateral(t)
        heading = math.atan2(vy, forward) if forward > 0 else 0.0
        return x, y, forward, vy, heading
