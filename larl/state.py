"""The simulator-neutral contract: ``TrafficState`` in, ``Control`` out.

Conventions (the whole package uses these; each simulator adapter converts at its border):

- ``x`` [m] runs along the road in the direction of travel; ``y`` [m] is lateral and points to
  the driver's **right**. Lane ``i`` has its centre at ``y = i · lane_width``.
- Lane 0 is the **leftmost** lane; lane ``lanes − 1`` the rightmost. A *left change* lowers the
  lane index, a *right change* raises it.
- ``heading`` [rad] is measured from +x toward +y (positive = pointing right), 0 = along the road.
- ``vx``, ``vy`` [m/s] are the velocity of the vehicle's centre in the same axes.
- Positions are vehicle centres (not bumpers); ``length``/``width`` [m] are the body size.
- Longitudinal motion is signed: ``VehicleState.speed`` is negative for a vehicle moving
  backwards (against its heading), so nothing above the adapters mistakes reversing for driving.
- ``VehicleState.lane`` is the lane whose centre is nearest to the vehicle's centre
  (:func:`lane_index`), in every adapter; :meth:`TrafficState.lanes_occupied` gives every lane the
  body overlaps (a changing vehicle straddles two).

An observation array holds the state exactly (float64): a header, the ego, then the K nearest
other vehicles by centre distance, each with a presence flag; ``decode(encode(s)) == s`` for any
state with at most K others (others come back sorted by distance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from larl.config import LANE_REACHED_TOL


def lane_index(y: float, lane_width: float, lanes: int) -> int:
    """Index of the lane containing lateral position ``y`` [m] (nearest centre), clamped to the road."""
    return min(max(int(math.floor(y / lane_width + 0.5)), 0), lanes - 1)


@dataclass(frozen=True)
class VehicleState:
    x: float  # [m]
    y: float  # [m]
    vx: float  # [m/s]
    vy: float  # [m/s]
    heading: float  # [rad]
    lane: int  # lane index, 0 = leftmost
    length: float = 5.0  # [m]
    width: float = 2.0  # [m]
    id: int = 0

    @property
    def speed(self) -> float:
        """Signed speed [m/s]: the velocity's magnitude, negative when it points backwards
        (against the heading)."""
        magnitude = math.hypot(self.vx, self.vy)
        forward = self.vx * math.cos(self.heading) + self.vy * math.sin(self.heading)
        return -magnitude if forward < 0 else magnitude

    @property
    def half_extent_y(self) -> float:
        """Half of the body's lateral extent [m] (its rotated rectangle projected on y)."""
        return 0.5 * (abs(self.length * math.sin(self.heading)) + abs(self.width * math.cos(self.heading)))

    @property
    def half_extent_x(self) -> float:
        """Half of the body's longitudinal extent [m] (projected on x)."""
        return 0.5 * (abs(self.length * math.cos(self.heading)) + abs(self.width * math.sin(self.heading)))

    def as_tuple(self) -> tuple[float, ...]:
        return (self.x, self.y, self.vx, self.vy, self.heading, self.lane, self.length, self.width, self.id)


@dataclass(frozen=True)
class TrafficState:
    ego: VehicleState
    others: tuple[VehicleState, ...]
    lanes: int  # number of lanes
    lane_width: float  # [m]
    time: float  # [s] since the episode started
    target_lane: int  # the ego's current target lane (equals ego.lane when not changing)

    def __post_init__(self) -> None:
        for vehicle in (self.ego, *self.others):
            values = vehicle.as_tuple()
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"non-finite value in vehicle {vehicle.id}: {vehicle}")
        if not (math.isfinite(self.time) and math.isfinite(self.lane_width)):
            raise ValueError(f"non-finite time {self.time!r} or lane width {self.lane_width!r}")
        if self.lanes < 1 or not 0 <= self.target_lane < self.lanes:
            raise ValueError(f"lanes={self.lanes} and target_lane={self.target_lane} are inconsistent")

    @property
    def changing(self) -> bool:
        """Whether a lane change is under way: the ego's centre is farther than
        ``LANE_REACHED_TOL`` from its target lane's centre."""
        return abs(self.ego.y - self.lane_center(self.target_lane)) >= LANE_REACHED_TOL

    def lane_center(self, lane: int) -> float:
        """Lateral position [m] of the centre of ``lane``."""
        return lane * self.lane_width

    def lane_of(self, y: float) -> int:
        """Lane index containing lateral position ``y`` [m], clamped to the road."""
        return lane_index(y, self.lane_width, self.lanes)

    def lanes_occupied(self, vehicle: VehicleState, horizon: float = 0.0) -> range:
        """Lanes whose area the body of ``vehicle`` overlaps now or, with ``horizon`` [s] > 0, at
        any time up to ``horizon`` at its current lateral velocity (a changing vehicle straddles
        two lanes; one about to cut in already occupies the lane it heads for)."""
        half = vehicle.half_extent_y
        drift = vehicle.vy * horizon
        low, high = vehicle.y - half + min(drift, 0.0), vehicle.y + half + max(drift, 0.0)
        first = math.floor(low / self.lane_width + 0.5)
        last = math.ceil(high / self.lane_width - 0.5)  # lane i spans ((i − ½)W, (i + ½)W), open
        return range(max(first, 0), min(last, self.lanes - 1) + 1)

    def _in_lane(self, vehicle: VehicleState, lane: int, occupancy: bool, horizon: float) -> bool:
        return lane in self.lanes_occupied(vehicle, horizon) if occupancy else self.lane_of(vehicle.y) == lane

    def vehicles_ahead(self, lane: int, occupancy: bool = False, horizon: float = 0.0) -> list[VehicleState]:
        """The vehicles ahead of the ego (x_i > x_ego) whose centre lies in ``lane`` (with ``occupancy``: whose body
        overlaps it, see :meth:`lanes_occupied`), in ``others``' order."""
        return [v for v in self.others if v.x > self.ego.x and self._in_lane(v, lane, occupancy, horizon)]

    def leader(self, lane: int, occupancy: bool = False, horizon: float = 0.0) -> VehicleState | None:
        """Nearest of :meth:`vehicles_ahead`."""
        return min(self.vehicles_ahead(lane, occupancy, horizon), key=lambda v: (v.x, v.id), default=None)

    def follower(self, lane: int, occupancy: bool = False, horizon: float = 0.0) -> VehicleState | None:
        """Nearest vehicle behind the ego (x_i <= x_ego) whose centre lies in ``lane`` (with
        ``occupancy``: whose body overlaps it)."""
        behind = [v for v in self.others if v.x <= self.ego.x and self._in_lane(v, lane, occupancy, horizon)]
        return max(behind, key=lambda v: (v.x, -v.id), default=None)

    def on_road(self, vehicle: VehicleState | None = None) -> bool:
        """Whether ``vehicle`` (default: ego) has its centre between the outer lane edges."""
        y = (vehicle or self.ego).y
        half = self.lane_width / 2.0
        return -half <= y <= self.lane_center(self.lanes - 1) + half


# ---------------------------------------------------------------- fixed-size array encoding
HEADER_FIELDS = ("time", "lanes", "lane_width", "target_lane")
VEHICLE_FIELDS = ("x", "y", "vx", "vy", "heading", "lane", "length", "width", "id")
SLOT = 1 + len(VEHICLE_FIELDS)  # presence flag + fields


def observation_size(max_vehicles: int) -> int:
    """Length of the observation array for K = ``max_vehicles`` others."""
    return len(HEADER_FIELDS) + len(VEHICLE_FIELDS) + max_vehicles * SLOT


def nearest_others(state: TrafficState, k: int) -> tuple[VehicleState, ...]:
    """The ``k`` other vehicles nearest to the ego (centre distance), nearest first."""
    ego = state.ego
    return tuple(sorted(state.others, key=lambda v: (math.hypot(v.x - ego.x, v.y - ego.y), v.id))[:k])


def encode(state: TrafficState, max_vehicles: int) -> np.ndarray:
    """Encode ``state`` into a float64 array (ego + the K nearest others with presence flags)."""
    obs = np.zeros(observation_size(max_vehicles), dtype=np.float64)
    obs[:4] = (state.time, state.lanes, state.lane_width, state.target_lane)
    offset = len(HEADER_FIELDS)
    obs[offset:offset + len(VEHICLE_FIELDS)] = state.ego.as_tuple()
    offset += len(VEHICLE_FIELDS)
    for i, vehicle in enumerate(nearest_others(state, max_vehicles)):
        start = offset + i * SLOT
        obs[start] = 1.0
        obs[start + 1:start + SLOT] = vehicle.as_tuple()
    return obs


def _vehicle(values: np.ndarray) -> VehicleState:
    x, y, vx, vy, heading, lane, length, width, vid = (float(v) for v in values)
    return VehicleState(x, y, vx, vy, heading, int(round(lane)), length, width, int(round(vid)))


def decode(obs: np.ndarray) -> TrafficState:
    """Inverse of :func:`encode` (works on float32 copies too, to float32 precision)."""
    obs = np.asarray(obs, dtype=np.float64)
    n_header, n_vehicle = len(HEADER_FIELDS), len(VEHICLE_FIELDS)
    if obs.ndim != 1 or (obs.size - n_header - n_vehicle) % SLOT:
        raise ValueError(f"observation of shape {obs.shape} is not a larl state encoding")
    time, lanes, lane_width, target_lane = obs[:n_header]
    ego = _vehicle(obs[n_header:n_header + n_vehicle])
    slots = obs[n_header + n_vehicle:].reshape(-1, SLOT)
    others = tuple(_vehicle(slot[1:]) for slot in slots if slot[0] > 0.5)
    return TrafficState(ego, others, int(round(lanes)), float(lane_width), float(time), int(round(target_lane)))


@dataclass(frozen=True)
class Control:
    """One control input, held for one control step Δt."""

    acceleration: float  # [m/s²]
    steering: float  # [rad] front-wheel angle, positive steers right (toward +y)


@dataclass(frozen=True)
class StepResult:
    """What a simulator reports after one control step."""

    state: TrafficState
    collision: bool
    offroad: bool
    info: dict = field(default_factory=dict)
    collision_partner: int | None = None  # id of the vehicle the ego collided with, when known
