"""SO-DM, the paper's safety-oriented decision-making baseline, as a lateral decider.

The paper (Section V, baselines) says of it only: "The SO-DM model encourages autonomous vehicles to
prioritize increasing speed while keeping safety in mind" (after Shu et al. 2023), and that it and
DRB-FSM run on "planners lacking a slack mechanism" (Section V-C) — here the ``hard`` MPC-DCBF
variant, its registry default. What it had to assume (``SODMConfig`` in ``larl/config.py``):

- a lane's utility is the speed it lets the ego reach: ``v_desired`` when no vehicle occupies it
  within ``horizon`` ahead, else the leader's speed raised toward ``v_desired`` in proportion to
  the free space (``gap / horizon``);
- an adjacent lane is safe when its leader is at least ``front_time_gap`` · v_ego and
  ``front_min_gap`` ahead and its follower at least ``rear_min_gap`` behind and not closing within
  ``rear_ttc``;
- it changes to the safe adjacent lane of highest utility when that beats its own lane's by
  ``min_gain`` (left first on a tie, overtaking on the left), and keeps otherwise, also while a
  change is under way (lane keep continues it).
"""

from __future__ import annotations

from larl.config import ACTION_KEEP, ACTION_LEFT, ACTION_RIGHT, SODMConfig
from larl.deciders import StateRuleDecider
from larl.lane_gaps import lane_gaps
from larl.state import TrafficState


def lane_utility(state: TrafficState, lane: int, config: SODMConfig) -> float:
    """The speed [m/s] ``lane`` lets the ego reach."""
    gaps = lane_gaps(state, lane)
    if gaps.front_gap > config.horizon:
        return config.v_desired
    share = max(gaps.front_gap, 0.0) / config.horizon
    return min(gaps.front_speed, config.v_desired) + share * max(config.v_desired - gaps.front_speed, 0.0)


def lane_safe(state: TrafficState, lane: int, config: SODMConfig) -> bool:
    """Whether a change into ``lane`` keeps the gaps of ``SODMConfig``."""
    gaps = lane_gaps(state, lane)
    front_ok = gaps.front_gap >= max(config.front_min_gap, config.front_time_gap * state.ego.vx)
    rear_ok = gaps.rear_gap >= config.rear_min_gap and (
        gaps.rear_closing <= 0 or gaps.rear_gap / gaps.rear_closing >= config.rear_ttc)
    return front_ok and rear_ok


class SODMDecider(StateRuleDecider):
    name = "so-dm"
    config = SODMConfig()

    @classmethod
    def action(cls, state: TrafficState) -> int:
        if state.changing:
            return ACTION_KEEP
        config, lane = cls.config, state.lane_of(state.ego.y)
        options = [(lane_utility(state, target, config), action)
                   for action, target in ((ACTION_LEFT, lane - 1), (ACTION_RIGHT, lane + 1))
                   if 0 <= target < state.lanes and lane_safe(state, target, config)]
        best = max(options, key=lambda option: option[0], default=None)  # the first (left) on a tie
        if best is not None and best[0] >= lane_utility(state, lane, config) + config.min_gain:
            return best[1]
        return ACTION_KEEP
