"""Deciders: batched maps from observations to the lateral action {0 left, 1 keep, 2 right}.

Registered by name (:data:`DECIDERS`, :func:`make_decider`):

- ``larl``: the LLM actor-critic from a checkpoint (greedy action, one batched model call);
- ``keep``: always lane keep (the planner alone, car-following);
- ``rule``: a gap-acceptance overtaking rule — when the leader in the ego's lane is within
  ``RULE_LOOKAHEAD`` and slower than the ego, change to the adjacent lane (left first) whose
  leader is farther than ``RULE_FRONT_GAP`` and whose follower is farther behind than
  ``RULE_REAR_GAP``; otherwise keep. Lanes are occupied by bodies, not centres: a vehicle
  straddling two lanes (changing) occupies both. A rule baseline in the spirit of the paper's FSM
  systems.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np

from larl.config import ACTION_KEEP, ACTION_LEFT, ACTION_RIGHT
from larl.reward import longitudinal_gap_ttc
from larl.state import TrafficState, decode

DECIDERS = ("larl", "keep", "rule")
RULE_LOOKAHEAD = 40.0  # [m] bumper gap to the ego-lane leader that triggers an overtaking check
RULE_FRONT_GAP = 30.0  # [m] free space needed ahead in the target lane (centre to centre)
RULE_REAR_GAP = 15.0  # [m] free space needed behind in the target lane (centre to centre)


class Decider(Protocol):
    name: str

    def decide(self, observations: np.ndarray) -> np.ndarray:
        """Actions (B,) for observations (B, obs_dim)."""


class KeepDecider:
    name = "keep"

    def decide(self, observations: np.ndarray) -> np.ndarray:
        return np.full(len(observations), ACTION_KEEP)


class RuleDecider:
    name = "rule"

    def decide(self, observations: np.ndarray) -> np.ndarray:
        return np.array([self.action(decode(row)) for row in observations])

    @staticmethod
    def action(state: TrafficState) -> int:
        ego = state.ego
        lane = state.lane_of(ego.y)
        if state.changing:
            return ACTION_KEEP  # a change is under way: lane keep continues it
        leader = state.leader(lane, occupancy=True)
        if leader is None or longitudinal_gap_ttc(ego, leader)[0] > RULE_LOOKAHEAD or leader.vx >= ego.vx:
            return ACTION_KEEP
        for action, target in ((ACTION_LEFT, lane - 1), (ACTION_RIGHT, lane + 1)):
            if not 0 <= target < state.lanes:
                continue
            # a vehicle occupies every lane its body overlaps (a changing one, two)
            ahead, behind = state.leader(target, occupancy=True), state.follower(target, occupancy=True)
            if (ahead is None or ahead.x - ego.x > RULE_FRONT_GAP) and \
                    (behind is None or ego.x - behind.x > RULE_REAR_GAP):
                return action
        return ACTION_KEEP


class PolicyDecider:
    """The LLM actor-critic: one batched call per step, greedy actions."""

    name = "larl"

    def __init__(self, checkpoint: Path, observation_space, action_space, compile: bool = False) -> None:
        from larl.policy.actor_critic import load_policy

        self.policy = load_policy(checkpoint, observation_space, action_space)
        if compile:
            self.policy.compile_backbone()

    def decide(self, observations: np.ndarray) -> np.ndarray:
        self.policy.clear_cache()  # every observation is new while driving
        return np.argmax(self.policy.action_probabilities(np.asarray(observations)), axis=1)


def make_decider(name: str, observation_space, action_space, checkpoint: Path | None = None,
                 compile: bool = False) -> Decider:
    """The registered decider ``name`` (``larl`` needs ``checkpoint``; ``compile`` compiles its
    frozen layers)."""
    if name == "keep":
        return KeepDecider()
    if name == "rule":
        return RuleDecider()
    if name == "larl":
        if checkpoint is None:
            raise ValueError("the larl decider needs a checkpoint")
        return PolicyDecider(Path(checkpoint), observation_space, action_space, compile)
    raise ValueError(f"unknown decider {name!r}; known: {', '.join(DECIDERS)}")
