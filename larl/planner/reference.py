"""Action → planner reference: the target lane and the reference speed.

A left/right change sets a target lane that stays set until the ego reaches it (its centre is
within ``lane_reached_tol`` of the target lane centre); actions received meanwhile do not
change it. A change that would leave the road is treated as lane keep and flagged illegal.
"""

from __future__ import annotations

from dataclasses import dataclass

from larl.config import ACTION_KEEP, ACTION_LEFT, ACTION_RIGHT, PlannerConfig
from larl.state import TrafficState


@dataclass(frozen=True)
class Reference:
    target_lane: int
    y_ref: float  # [m] centre of the target lane
    v_ref: float  # [m/s]
    illegal: bool = False  # the action asked for a lane that does not exist
    started_change: bool = False  # this action started a new lane change


def is_legal(action: int, lane: int, lanes: int) -> bool:
    """Whether ``action`` keeps the ego on the road from ``lane`` (lane keep always is)."""
    if action == ACTION_LEFT:
        return lane > 0
    if action == ACTION_RIGHT:
        return lane < lanes - 1
    if action == ACTION_KEEP:
        return True
    raise ValueError(f"unknown action {action!r}; expected 0 (left), 1 (keep) or 2 (right)")


class ReferenceTracker:
    """Keeps the target lane across decisions."""

    def __init__(self, config: PlannerConfig) -> None:
        self.config = config
        self.target_lane = 0
        self.changing = False

    def reset(self, state: TrafficState) -> None:
        self.target_lane = state.ego.lane
        self.changing = False

    def update(self, action: int, state: TrafficState) -> Reference:
        """Reference for ``action`` taken in ``state``."""
        lane = state.ego.lane
        legal = is_legal(action, lane, state.lanes)
        if self.changing and abs(state.ego.y - state.lane_center(self.target_lane)) < self.config.lane_reached_tol:
            self.changing = False
        if not self.changing:
            self.target_lane = lane
        started = not self.changing and legal and action != ACTION_KEEP
        if started:
            self.target_lane = lane + (-1 if action == ACTION_LEFT else 1)
            self.changing = True
        return Reference(target_lane=self.target_lane, y_ref=state.lane_center(self.target_lane),
                         v_ref=self.config.v_ref, illegal=not legal, started_change=started)
