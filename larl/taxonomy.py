"""Failure taxonomy: every failed track classified from its step log (metrics version 2).

Rules, applied in order to the first failure (:func:`larl.metrics.first_failure`):

1. ``unsolvable`` / ``off-road``: the first failure is an unsolvable planner step / the ego's
   centre leaving the road.
2. ``spawn conflict``: a collision on a seed the spawn oracle (:mod:`larl.oracle`) calls
   unsurvivable in lane, within its horizon.
3. For the other collisions, from the partner's relative geometry at the collision
   (:func:`larl.step_log.collision_geometry`): the contact is *longitudinal* when the bodies
   overlap less along x than along y (front or rear bumper hit), else *lateral*.
   - ``ego rear-ended``: longitudinal contact with a partner behind (dx < 0);
   - ``side-swipe during an ego change``: lateral contact while the ego changes lanes;
   - ``cut-in by another vehicle``: the partner moves laterally toward the ego
     (|vy| ≥ ``CUT_IN_LATERAL_SPEED``) while the ego keeps its lane;
   - ``ego rear-ends its leader``: longitudinal contact with a partner ahead;
   - ``other``: anything else (say a lateral contact with neither vehicle changing).
"""

from __future__ import annotations

from larl.config import CUT_IN_LATERAL_SPEED, SPAWN_ORACLE_HORIZON
from larl.metrics import first_failure

CLASSES = ("ego rear-ends its leader", "ego rear-ended", "side-swipe during an ego change",
           "cut-in by another vehicle", "spawn conflict", "unsolvable", "off-road", "other")


def classify(steps: dict | list[dict], survivable: bool | None, dt: float, offroad_fails: bool = True) -> str | None:
    """The failure class of a track (None for a track with no failure).

    ``steps`` is the step log, as a list of step records or as the stored dict of columns;
    ``survivable`` the spawn oracle's verdict (None: unknown, never a spawn conflict)."""
    records = steps if isinstance(steps, list) else [dict(zip(steps, row, strict=True))
                                                      for row in zip(*steps.values(), strict=True)]
    kind, index = first_failure(records, offroad_fails)
    if kind is None:
        return None
    if kind == "unsolvable":
        return "unsolvable"
    if kind == "offroad":
        return "off-road"
    if survivable is False and (index + 1) * dt <= SPAWN_ORACLE_HORIZON:
        return "spawn conflict"
    geometry = records[index].get("collision_with")
    if geometry is None:
        return "other"
    longitudinal = geometry["overlap_x"] <= geometry["overlap_y"]
    ego_changing = bool(records[index].get("changing"))
    if longitudinal and geometry["dx"] < 0:
        return "ego rear-ended"
    if not longitudinal and ego_changing:
        return "side-swipe during an ego change"
    toward_ego = geometry["vy"] * geometry["dy"] < 0
    if not ego_changing and toward_ego and abs(geometry["vy"]) >= CUT_IN_LATERAL_SPEED:
        return "cut-in by another vehicle"
    if longitudinal and geometry["dx"] > 0:
        return "ego rear-ends its leader"
    return "other"
