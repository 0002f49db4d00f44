"""Initial traffic exactly as highway-env's ``highway-v0`` places it, for any simulator.

highway-env's ``HighwayEnv._create_vehicles`` creates the ego and then ``vehicles_count``
background vehicles with ``Vehicle.create_random``: each on a uniformly random lane, with speed
``U(21, 24)`` m/s (the ego: 25 m/s), placed

    offset = spacing · (12 + speed) · exp(−5/40 · lanes),   x = x_front + offset · U(0.9, 1.1)

ahead of the front-most vehicle so far (the first at ``3 · offset``), with ``spacing = 2`` for
the ego and ``1 / vehicles_density`` for the others. :func:`initial_traffic` replays the same
random draws in the same order from ``numpy.random.default_rng(seed)`` (gymnasium's seeding),
so a seed gives the *same* initial scene in highway-env and in SUMO (a test checks this against
highway-env itself). Positions are vehicle centres along the road [m].
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from larl.config import (
    EGO_INITIAL_SPEED,
    EGO_SPACING,
    HIGHWAY_SPEED_LIMIT,
    INITIAL_SPEED_RANGE,
    VEHICLE_LENGTH,
    VEHICLE_WIDTH,
    ScenarioConfig,
    expected_vehicle_gap,
)
from larl.variants import SPAWN_BUMPER_GAP, TrafficVariant, speed_limit

IDM_DELTA_RANGE = (3.5, 4.5)  # highway-env's IDMVehicle.randomize_behavior draw (consumed, not used)


@dataclass(frozen=True)
class PlacedVehicle:
    x: float  # [m] centre, along the road
    lane: int  # larl lane index, 0 = leftmost (highway-env's lane id)
    speed: float  # [m/s]
    desired_speed: float  # [m/s] the IDM target speed (default traffic: the initial speed)
    length: float = VEHICLE_LENGTH  # [m]
    width: float = VEHICLE_WIDTH  # [m]
    vehicle_type: str = "car"  # the traffic variant's type name ("ego" for the ego)


def placement_offset(speed: float, spacing: float, lanes: int) -> float:
    """Mean gap [m] that ``create_random`` leaves before a vehicle of ``speed`` [m/s]."""
    return expected_vehicle_gap(1.0 / spacing, lanes, speed)


def initial_traffic(scenario: ScenarioConfig, seed: int, variant: TrafficVariant | None = None) -> list[PlacedVehicle]:
    """The ego (first) and the ``scenario.vehicles_count`` background vehicles for ``seed``: highway-env's
    placement (:func:`highway_placement`) under the variant's speed limit, then the variant's types
    and desired speeds (:func:`vary_traffic`)."""
    placed = highway_placement(scenario, seed, speed_limit(variant, HIGHWAY_SPEED_LIMIT))
    return placed if variant is None else vary_traffic(placed, seed, variant)


def highway_placement(scenario: ScenarioConfig, seed: int, limit: float = HIGHWAY_SPEED_LIMIT) -> list[PlacedVehicle]:
    """highway-env's own draws for ``seed`` on lanes limited to ``limit`` [m/s] (it draws speeds from
    U(0.7, 0.8) · limit): 5-m cars whose desired speed is their initial speed."""
    rng = np.random.default_rng(seed)
    lanes = scenario.lanes
    placed: list[PlacedVehicle] = []
    speed_range = tuple(v * limit / HIGHWAY_SPEED_LIMIT for v in INITIAL_SPEED_RANGE)

    def create_random(speed: float | None, spacing: float) -> PlacedVehicle:
        rng.choice(["0"])  # highway-env draws the road segment (one: "0" → "1") ...
        rng.choice(["1"])
        lane = int(rng.choice(lanes))  # ... then the lane
        if speed is None:
            speed = float(rng.uniform(*speed_range))
        offset = placement_offset(speed, spacing, lanes)
        x0 = max(v.x for v in placed) if placed else 3.0 * offset
        return PlacedVehicle(x=float(x0 + offset * rng.uniform(0.9, 1.1)), lane=lane, speed=speed,
                             desired_speed=speed)

    placed.append(dataclasses.replace(create_random(EGO_INITIAL_SPEED, EGO_SPACING), vehicle_type="ego"))
    for _ in range(scenario.vehicles_count):
        placed.append(create_random(None, 1.0 / scenario.vehicles_density))
        rng.uniform(*IDM_DELTA_RANGE)
    return placed


def vary_traffic(placed: list[PlacedVehicle], seed: int, variant: TrafficVariant) -> list[PlacedVehicle]:
    """``placed`` with each background vehicle's type and desired speed drawn from streams of their
    own (capped at the speed limit), and, when some vehicles are not 5-m cars, vehicles moved forward
    along their lane until consecutive bodies are ``SPAWN_BUMPER_GAP`` apart (:func:`spread_sized`)."""
    limit = speed_limit(variant, HIGHWAY_SPEED_LIMIT)
    count = len(placed) - 1
    types, factors = variant.vehicle_type_draws(seed, count), variant.desired_speed_factors(seed, count)
    varied = [placed[0], *(dataclasses.replace(v, length=t.length, width=t.width, vehicle_type=t.name,
                                               desired_speed=float(min(v.speed * f, limit)))
                           for v, t, f in zip(placed[1:], types, factors, strict=True))]
    return spread_sized(varied) if variant.sized else varied


def spread_sized(placed: list[PlacedVehicle], gap: float = SPAWN_BUMPER_GAP) -> list[PlacedVehicle]:
    """``placed`` with each vehicle moved forward (never back) until it is ``gap`` [m] bumper to
    bumper ahead of the vehicle behind it in its lane (the ego first, order kept)."""
    moved = list(placed)
    for lane in {v.lane for v in placed}:
        behind = None
        for i in sorted((i for i, v in enumerate(placed) if v.lane == lane), key=lambda i: placed[i].x):
            vehicle = moved[i]
            if behind is not None:
                least = behind.x + (behind.length + vehicle.length) / 2.0 + gap
                if vehicle.x < least:
                    moved[i] = vehicle = dataclasses.replace(vehicle, x=least)
            behind = vehicle
    return moved


def vehicles_per_km_per_lane(scenario: ScenarioConfig) -> float:
    """Mean initial density [veh/km/lane] of the background traffic (mean speed of the range)."""
    return 1000.0 / expected_vehicle_gap(scenario.vehicles_density, scenario.lanes) / scenario.lanes
