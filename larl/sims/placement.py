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

from dataclasses import dataclass

import numpy as np

from larl.config import EGO_INITIAL_SPEED, EGO_SPACING, INITIAL_SPEED_RANGE, ScenarioConfig, expected_vehicle_gap

IDM_DELTA_RANGE = (3.5, 4.5)  # highway-env's IDMVehicle.randomize_behavior draw (consumed, not used)


@dataclass(frozen=True)
class PlacedVehicle:
    x: float  # [m] centre, along the road
    lane: int  # larl lane index, 0 = leftmost (highway-env's lane id)
    speed: float  # [m/s]; for background vehicles also their desired speed (IDM target speed)


def placement_offset(speed: float, spacing: float, lanes: int) -> float:
    """Mean gap [m] that ``create_random`` leaves before a vehicle of ``speed`` [m/s]."""
    return expected_vehicle_gap(1.0 / spacing, lanes, speed)


def initial_traffic(scenario: ScenarioConfig, seed: int) -> list[PlacedVehicle]:
    """The ego (first) and the ``scenario.vehicles_count`` background vehicles for ``seed``."""
    rng = np.random.default_rng(seed)
    lanes = scenario.lanes
    placed: list[PlacedVehicle] = []

    def create_random(speed: float | None, spacing: float) -> PlacedVehicle:
        rng.choice(["0"])  # highway-env draws the road segment (one: "0" → "1") ...
        rng.choice(["1"])
        lane = int(rng.choice(lanes))  # ... then the lane
        if speed is None:
            speed = float(rng.uniform(*INITIAL_SPEED_RANGE))
        offset = placement_offset(speed, spacing, lanes)
        x0 = max(v.x for v in placed) if placed else 3.0 * offset
        return PlacedVehicle(x=float(x0 + offset * rng.uniform(0.9, 1.1)), lane=lane, speed=speed)

    placed.append(create_random(EGO_INITIAL_SPEED, EGO_SPACING))
    for _ in range(scenario.vehicles_count):
        placed.append(create_random(None, 1.0 / scenario.vehicles_density))
        rng.uniform(*IDM_DELTA_RANGE)
    return placed


def vehicles_per_km_per_lane(scenario: ScenarioConfig) -> float:
    """Mean initial density [veh/km/lane] of the background traffic (mean speed of the range)."""
    return 1000.0 / expected_vehicle_gap(scenario.vehicles_density, scenario.lanes) / scenario.lanes
