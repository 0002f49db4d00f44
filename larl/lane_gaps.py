"""Bumper gaps and closing speeds to the vehicles ahead of and behind the ego in a lane, by body
occupancy (a changing vehicle occupies both lanes it straddles): what the rule-based deciders see."""

from __future__ import annotations

import math
from dataclasses import dataclass

from larl.state import TrafficState
from larl.step_log import bumper_gap


@dataclass(frozen=True)
class LaneGaps:
    front_gap: float  # [m] to the nearest vehicle ahead (inf: none)
    front_speed: float  # [m/s] its vx (inf: none)
    rear_gap: float  # [m] to the nearest vehicle behind (inf: none)
    rear_closing: float  # [m/s] how fast it closes in on the ego (<= 0: not closing)


def lane_gaps(state: TrafficState, lane: int) -> LaneGaps:
    """The gaps of ``lane`` around the ego."""
    ego = state.ego
    ahead, behind = state.leader(lane, occupancy=True), state.follower(lane, occupancy=True)
    return LaneGaps(math.inf if ahead is None else bumper_gap(ego, ahead), math.inf if ahead is None else ahead.vx,
                    math.inf if behind is None else bumper_gap(ego, behind),
                    0.0 if behind is None else behind.vx - ego.vx)
