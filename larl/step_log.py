"""What a step log records about the scene around the ego, compactly (rounded to 0.01).

- :func:`neighbours`: the leader and follower of the ego's lane, the target lane and both
  adjacent lanes, by body occupancy (:meth:`larl.state.TrafficState.lanes_occupied`), each as
  ``[id, gap, vx, dy]``: bumper gap [m] (negative when the bodies overlap longitudinally), the
  vehicle's vx [m/s] and its lateral offset y_i − y_e [m]. Roles are ``"<lane>.<lead|follow>"``
  with lane one of ``ego``, ``target`` (only while it differs from the ego's), ``left``, ``right``.
- :func:`collision_geometry`: the collision partner's id and the relative geometry at the
  collision (dx, dy [m], the partner's vx, vy [m/s], heading [rad], length, width [m]) and the
  bodies' longitudinal / lateral overlaps [m] (positive = overlapping).
"""

from __future__ import annotations

from larl.state import TrafficState, VehicleState

LANE_ROLES = ("ego", "target", "left", "right")


def _r(value: float) -> float:
    return round(float(value), 2)


def bumper_gap(ego: VehicleState, other: VehicleState) -> float:
    """Longitudinal bumper-to-bumper gap [m] between two bodies (negative when they overlap)."""
    return abs(other.x - ego.x) - ego.half_extent_x - other.half_extent_x


def neighbours(state: TrafficState) -> dict[str, list[float]]:
    """The neighbours that matter, ``{role: [id, gap, vx, dy]}`` (absent roles are left out)."""
    ego, lane = state.ego, state.lane_of(state.ego.y)
    lanes = {"ego": lane, "target": state.target_lane if state.target_lane != lane else None,
             "left": lane - 1, "right": lane + 1}
    out: dict[str, list[float]] = {}
    for role in LANE_ROLES:
        index = lanes[role]
        if index is None or not 0 <= index < state.lanes:
            continue
        for kind, vehicle in (("lead", state.leader(index, occupancy=True)),
                              ("follow", state.follower(index, occupancy=True))):
            if vehicle is not None:
                gap, offset = bumper_gap(ego, vehicle), vehicle.y - ego.y
                out[f"{role}.{kind}"] = [vehicle.id, _r(gap), _r(vehicle.vx), _r(offset)]
    return out


def collision_geometry(state: TrafficState, partner: int | None) -> dict | None:
    """The collision partner and the relative geometry at the collision (None without a partner)."""
    other = next((v for v in state.others if v.id == partner), None) if partner is not None else None
    if other is None:
        return None
    ego = state.ego
    return {"id": other.id, "dx": _r(other.x - ego.x), "dy": _r(other.y - ego.y), "vx": _r(other.vx),
            "vy": _r(other.vy), "heading": round(other.heading, 4), "length": _r(other.length),
            "width": _r(other.width), "overlap_x": _r(-bumper_gap(ego, other)),
            "overlap_y": _r(ego.half_extent_y + other.half_extent_y - abs(other.y - ego.y))}
