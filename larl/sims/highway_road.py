"""highway-env's ``Road`` with its two O(N²) Python loops narrowed by vectorised pre-filters.

Profiled on ``lane-4-density-2.0`` (50 background vehicles), highway-env spends ~45 % of a step
in ``Road.neighbour_vehicles`` (every IDM/MOBIL decision projects every vehicle onto a lane)
and ~25 % in ``Road.step``'s pairwise collision checks. ``VectorisedRoad`` computes the same
quantities for all vehicles at once with numpy, keeps only the vehicles that can matter — with
a margin (``EPS``) far above numpy's rounding differences — and runs highway-env's own exact
code on those, in the original order. The result is therefore identical, not approximate:
``tests/test_highway_road.py`` steps stock and vectorised roads side by side and compares every
vehicle's state bit for bit. Roads with objects, connected-lane search or curved lanes take the
stock code.
"""

from __future__ import annotations

import numpy as np
from highway_env.road.lane import StraightLane
from highway_env.road.road import Road

EPS = 1e-6  # pre-filter margin [m]; numpy's and highway-env's arithmetic differ by ~1e-12 m


class VectorisedRoad(Road):
    """A drop-in ``Road`` (same state, same results) for highway-env's straight multi-lane roads."""

    _projections: dict | None = None  # lane index → ``_projection``, only during ``act`` (positions fixed)

    def act(self) -> None:
        """Every vehicle decides; positions do not move meanwhile, so lane projections are shared."""
        self._projections = {}
        try:
            super().act()
        finally:
            self._projections = None

    def _vehicle_positions(self) -> np.ndarray:
        return np.array([v.position for v in self.vehicles], dtype=float).reshape(-1, 2)

    def _stock(self) -> bool:
        return bool(self.objects) or bool(getattr(self, "neighbour_vehicles_connected_lanes", False))

    def _projection(self, lane_index, lane: StraightLane) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every vehicle's longitudinal coordinate s [m] on ``lane``, and whether it may be / surely
        is on it by highway-env's ``on_lane(margin=1)``."""
        cache = self._projections
        if cache is not None and lane_index in cache:
            return cache[lane_index]
        delta = self._vehicle_positions() - lane.start
        s_all = delta[:, 0] * lane.direction[0] + delta[:, 1] * lane.direction[1]
        lat_all = np.abs(delta[:, 0] * lane.direction_lateral[0] + delta[:, 1] * lane.direction_lateral[1])
        half_width = lane.width / 2 + 1.0
        low, high = -lane.VEHICLE_LENGTH, lane.length + lane.VEHICLE_LENGTH
        maybe_on = (lat_all <= half_width + EPS) & (s_all >= low - EPS) & (s_all < high + EPS)
        surely_on = (lat_all <= half_width - EPS) & (s_all >= low + EPS) & (s_all < high - EPS)
        if cache is not None:
            cache[lane_index] = s_all, maybe_on, surely_on
        return s_all, maybe_on, surely_on

    def neighbour_vehicles(self, vehicle, lane_index=None):
        """Leader and follower of ``vehicle`` on ``lane_index`` (highway-env's definition)."""
        lane_index = lane_index or vehicle.lane_index
        if not lane_index:
            return None, None
        lane = self.network.get_lane(lane_index)
        if self._stock() or type(lane) is not StraightLane:
            return super().neighbour_vehicles(vehicle, lane_index)
        s_all, maybe_on, surely_on = self._projection(lane_index, lane)
        others = np.array([v is not vehicle for v in self.vehicles])
        s = lane.local_coordinates(vehicle.position)[0]
        # The leader minimises s_v over the vehicles on the lane with s_v >= s: any vehicle beyond
        # the nearest one that is surely on the lane and surely ahead cannot be it (same behind).
        nearest_ahead = s_all[others & surely_on & (s_all >= s + EPS)].min(initial=np.inf)
        nearest_behind = s_all[others & surely_on & (s_all < s - EPS)].max(initial=-np.inf)
        relevant = others & maybe_on & (((s_all >= s - EPS) & (s_all <= nearest_ahead + EPS))
                                        | ((s_all < s + EPS) & (s_all >= nearest_behind - EPS)))
        return _scan(lane, s, [self.vehicles[i] for i in np.flatnonzero(relevant)])

    def step(self, dt: float) -> None:
        """Move every vehicle, then check collisions — only for pairs within reach of each other."""
        if self._stock():
            super().step(dt)
            return
        for vehicle in self.vehicles:
            vehicle.step(dt)
        vehicles = self.vehicles
        positions = self._vehicle_positions()
        diagonal = np.array([v.diagonal for v in vehicles], dtype=float)
        speed = np.array([v.speed for v in vehicles], dtype=float)
        gap = positions[None, :, :] - positions[:, None, :]
        distance = np.sqrt(gap[..., 0] ** 2 + gap[..., 1] ** 2)
        # objects.py's pre-check for the pair (i, j), i earlier in the list: within reach if
        # |p_j - p_i| <= (d_i + d_j) / 2 + v_i · dt
        reach = (diagonal[:, None] + diagonal[None, :]) / 2 + speed[:, None] * dt
        first, second = np.nonzero(np.triu(distance <= reach + EPS, k=1))  # row-major: stock order
        for i, j in zip(first, second, strict=True):
            vehicles[i].handle_collisions(vehicles[j], dt)


class ForwardOnly:
    """Road mixin: after every simulation step no vehicle's speed is below zero.

    Stock highway-env lets a vehicle's speed fall to ``Vehicle.MIN_SPEED`` = −40 m/s, so an IDM
    vehicle stopped behind a closer leader rolls backwards (into whoever is behind it). Here a
    braking command at standstill holds the vehicle at zero: the position of the next sub-step
    uses the floored speed, so nothing moves backwards. The ego is always held; the background
    vehicles too unless ``stock_reversing`` (highway-env's own behaviour).
    """

    ego = None  # the vehicle that never reverses, whatever ``stock_reversing`` says
    stock_reversing: bool = False

    def step(self, dt: float) -> None:
        super().step(dt)
        for vehicle in self.vehicles:
            if vehicle.speed < 0.0 and (vehicle is self.ego or not self.stock_reversing):
                vehicle.speed = 0.0


class CrashClearing:
    """Road mixin: with ``clear_crashes``, background vehicles that crash leave the road at once.

    highway-env keeps a crashed vehicle in its lane, braking to a stop, for the rest of the episode
    (``Vehicle.act``), and its IDM/MOBIL followers queue behind it for good: a kinematic bicycle at
    standstill cannot steer out. At high densities the initial placement makes background vehicles
    collide within the first seconds, so such a block decides much of a track's progress. Cleared,
    they vanish after the simulation sub-step of the crash. Nothing is cleared once the ego has
    crashed (the episode ends; its partner stays on the road).
    """

    ego = None
    clear_crashes: bool = False

    def step(self, dt: float) -> None:
        super().step(dt)
        if self.clear_crashes and not self.ego.crashed:
            self.vehicles = [v for v in self.vehicles if v is self.ego or not v.crashed]


class ForwardOnlyRoad(CrashClearing, ForwardOnly, Road):
    """highway-env's stock ``Road`` with :class:`ForwardOnly` (and :class:`CrashClearing`)."""


class ForwardOnlyVectorisedRoad(CrashClearing, ForwardOnly, VectorisedRoad):
    """:class:`VectorisedRoad` with :class:`ForwardOnly` (and :class:`CrashClearing`)."""


def _scan(lane: StraightLane, s: float, candidates: list):
    """highway-env's own leader/follower loop (``Road.neighbour_vehicles``) over ``candidates``."""
    s_front = s_rear = None
    v_front = v_rear = None
    for v in candidates:
        s_v, lat_v = lane.local_coordinates(v.position)
        if not lane.on_lane(v.position, s_v, lat_v, margin=1):
            continue
        if s <= s_v and (s_front is None or s_v <= s_front):
            s_front, v_front = s_v, v
        if s_v < s and (s_rear is None or s_v > s_rear):
            s_rear, v_rear = s_v, v
    return v_front, v_rear
