"""Action → planner reference: the target lane and the reference speed.

Lane-change semantics (the README's "Lane changes"):

- Not changing: *lane keep* holds the current lane; *left/right change* starts a change to the
  adjacent lane (a change that would leave the road is treated as lane keep and flagged illegal).
- While a change is under way, *lane keep* and the action toward the target continue it; the
  **opposite action aborts** it: the target becomes the origin lane (a change back, which the
  opposite action can abort in turn).
- The planner also aborts on its own when the target lane is blocked
  (:meth:`larl.planner.mpc_dcbf.MPCDCBFPlanner.plan`), through :meth:`ReferenceTracker.abort`.
- A change ends when the ego's centre is within ``lane_reached_tol`` of the target lane's centre
  (:meth:`larl.state.TrafficState.changing`, so the state itself shows a change in progress).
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
    origin_lane: int  # the lane a change under way started from (= target_lane when not changing)
    illegal: bool = False  # the action asked for a lane that does not exist
    started_change: bool = False  # this action started a new lane change
    aborted_change: bool = False  # this action aborted the change under way

    @property
    def changing(self) -> bool:
        return self.target_lane != self.origin_lane


def is_legal(action: int, lane: int, lanes: int) -> bool:
    """Whether ``action`` keeps the ego on the road from ``lane`` (lane keep always is)."""
    if action == ACTION_LEFT:
        return lane > 0
    if action == ACTION_RIGHT:
        return lane < lanes - 1
    if action == ACTION_KEEP:
        return True
    raise ValueError(f"unknown action {action!r}; expected 0 (left), 1 (keep) or 2 (right)")


def legal_actions(state: TrafficState, commit: bool = False) -> tuple[bool, bool, bool]:
    """Which of (left, keep, right) change something in ``state`` (:class:`ReferenceTracker`'s semantics):
    not changing, the changes that stay on the road and lane keep; during a change, lane keep (it
    continues the change, as the action toward the target does) and the opposite action (it aborts),
    or with ``commit`` lane keep alone (a change, once started, is the planner's to abort)."""
    if state.changing:
        toward_right = state.lane_center(state.target_lane) > state.ego.y
        return (toward_right and not commit, True, not toward_right and not commit)
    lane = state.lane_of(state.ego.y)
    return tuple(is_legal(action, lane, state.lanes) for action in (ACTION_LEFT, ACTION_KEEP, ACTION_RIGHT))


def _direction(action: int) -> int:
    """−1 for a left change, +1 for a right change, 0 for lane keep."""
    return {ACTION_LEFT: -1, ACTION_KEEP: 0, ACTION_RIGHT: 1}[action]


class ReferenceTracker:
    """Keeps the target and origin lanes across decisions."""

    def __init__(self, config: PlannerConfig) -> None:
        self.config = config
        self.target_lane = 0
        self.origin_lane = 0

    @property
    def changing(self) -> bool:
        return self.target_lane != self.origin_lane

    def reset(self, state: TrafficState) -> None:
        self.target_lane = self.origin_lane = state.lane_of(state.ego.y)

    def _reference(self, state: TrafficState, **flags: bool) -> Reference:
        return Reference(target_lane=self.target_lane, y_ref=state.lane_center(self.target_lane),
                         v_ref=self.config.v_ref, origin_lane=self.origin_lane, **flags)

    def update(self, action: int, state: TrafficState) -> Reference:
        """Reference for ``action`` taken in ``state``."""
        lane = state.lane_of(state.ego.y)
        legal = is_legal(action, lane, state.lanes)
        if self.changing and abs(state.ego.y - state.lane_center(self.target_lane)) < self.config.lane_reached_tol:
            self.origin_lane = self.target_lane  # the change is complete
        direction = _direction(action)
        if self.changing:
            if direction == self.origin_lane - self.target_lane:  # the opposite action
                return self.abort(state, aborted_change=True)
            return self._reference(state, illegal=not legal)
        self.target_lane = self.origin_lane = lane
        started = legal and direction != 0
        if started:
            self.target_lane = lane + direction
        return self._reference(state, illegal=not legal, started_change=started)

    def abort(self, state: TrafficState, **flags: bool) -> Reference:
        """Turn the change under way back to its origin lane; the reference for it."""
        self.origin_lane, self.target_lane = self.target_lane, self.origin_lane
        return self._reference(state, **flags)
