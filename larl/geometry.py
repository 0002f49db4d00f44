"""Oriented-rectangle overlap (the separating-axis test highway-env uses for collisions)."""

from __future__ import annotations

import math

import numpy as np

from larl.state import VehicleState


def corners(vehicle: VehicleState) -> np.ndarray:
    """The body's four corners (4, 2) [m] in larl's axes."""
    c, s = math.cos(vehicle.heading), math.sin(vehicle.heading)
    half_l, half_w = vehicle.length / 2.0, vehicle.width / 2.0
    local = np.array([[half_l, half_w], [half_l, -half_w], [-half_l, -half_w], [-half_l, half_w]])
    return np.array([vehicle.x, vehicle.y]) + local @ np.array([[c, s], [-s, c]])


def bodies_overlap(a: VehicleState, b: VehicleState) -> bool:
    """True when the two bodies overlap with positive area (touching edges do not count)."""
    if math.hypot(a.x - b.x, a.y - b.y) > (math.hypot(a.length, a.width) + math.hypot(b.length, b.width)) / 2.0:
        return False
    pa, pb = corners(a), corners(b)
    for heading in (a.heading, b.heading):
        c, s = math.cos(heading), math.sin(heading)
        for axis in (np.array([c, s]), np.array([-s, c])):
            qa, qb = pa @ axis, pb @ axis
            if qa.max() <= qb.min() or qb.max() <= qa.min():
                return False
    return True
