"""DRB-FSM, the paper's finite-state-machine baseline for driving behaviour reasoning, as a lateral
decider with one state machine per episode.

The paper (Section V, baselines): "The FSM-based decision-making approach for DBR determines
suitable driving behaviors through state transitions, effectively coordinating vehicle motion and
improving overall driving flexibility" (after Chen et al. 2020), on a planner "lacking a slack
mechanism" (Section V-C): the ``hard`` MPC-DCBF variant, its registry default. The states and
transitions are assumed (``DRBFSMConfig`` in ``larl/config.py``):

- **keep** → **prepare** (toward the left lane if it exists and offers more space ahead, else the
  right) when the ego's leader is within ``lookahead`` and slower than both the ego and
  ``v_desired`` by ``speed_margin``;
- **prepare** → **change** once the target lane's gaps have been acceptable (``front_gap`` ahead,
  ``rear_gap`` behind) for ``accept_time``; back to **keep** when the slower leader is gone or after
  ``prepare_timeout``;
- **change** (the change action once, then lane keep, which continues it) → **keep** when the ego
  reaches the target lane or the planner turned the change back; a follower in the target lane
  closer than ``abort_rear_gap`` aborts it (the opposite action).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import numpy as np

from larl.config import ACTION_KEEP, ACTION_LEFT, ACTION_RIGHT, CONTROL_STEP, DRBFSMConfig
from larl.deciders import EpisodeMemory
from larl.lane_gaps import lane_gaps
from larl.state import TrafficState, decode

KEEP, PREPARE, CHANGE = "keep", "prepare", "change"


@dataclass
class Machine:
    """One episode's state: the behaviour, the target lane, and the time spent [s]."""

    behaviour: str = KEEP
    target: int = 0
    preparing: float = 0.0  # [s] in prepare
    accepted: float = 0.0  # [s] the gap has been acceptable


def _wants_change(state: TrafficState, config: DRBFSMConfig) -> bool:
    gaps = lane_gaps(state, state.lane_of(state.ego.y))
    limit = min(state.ego.vx, config.v_desired) - config.speed_margin
    return gaps.front_gap <= config.lookahead and gaps.front_speed < limit


def _choose_target(state: TrafficState) -> int | None:
    lane = state.lane_of(state.ego.y)
    options = [t for t in (lane - 1, lane + 1) if 0 <= t < state.lanes]
    return max(options, key=lambda t: (lane_gaps(state, t).front_gap, t == lane - 1), default=None)


def _acceptable(state: TrafficState, lane: int, config: DRBFSMConfig) -> bool:
    gaps = lane_gaps(state, lane)
    return gaps.front_gap >= config.front_gap and gaps.rear_gap >= config.rear_gap


def step(machine: Machine, state: TrafficState, config: DRBFSMConfig, dt: float = CONTROL_STEP) -> int:
    """Advance ``machine`` by one decision in ``state``; the action it takes."""
    lane = state.lane_of(state.ego.y)
    toward = ACTION_LEFT if machine.target < lane else ACTION_RIGHT
    if machine.behaviour == CHANGE:
        if state.target_lane != machine.target or (lane == machine.target and not state.changing):
            machine.behaviour = KEEP  # arrived, or the planner turned the change back
        elif lane_gaps(state, machine.target).rear_gap < config.abort_rear_gap and lane != machine.target:
            machine.behaviour = KEEP
            return ACTION_RIGHT if toward == ACTION_LEFT else ACTION_LEFT  # the opposite action aborts
        else:
            return ACTION_KEEP  # lane keep continues the change
    if machine.behaviour == KEEP:
        target = _choose_target(state) if not state.changing and _wants_change(state, config) else None
        if target is None:
            return ACTION_KEEP
        machine.behaviour, machine.target, machine.preparing, machine.accepted = PREPARE, target, 0.0, 0.0
    # prepare
    machine.preparing += dt
    if not _wants_change(state, config) or machine.preparing > config.prepare_timeout:
        machine.behaviour = KEEP
        return ACTION_KEEP
    machine.accepted = machine.accepted + dt if _acceptable(state, machine.target, config) else 0.0
    if machine.accepted + 1e-9 >= config.accept_time:
        machine.behaviour = CHANGE
        return ACTION_LEFT if machine.target < lane else ACTION_RIGHT
    return ACTION_KEEP


class DRBFSMDecider:
    name = "drb-fsm"

    def __init__(self, config: DRBFSMConfig | None = None) -> None:
        self.config = config or DRBFSMConfig()
        self.machines = EpisodeMemory(Machine)

    def decide(self, observations: np.ndarray, keys: Sequence[Hashable] | None = None) -> np.ndarray:
        if keys is None:
            raise ValueError("drb-fsm keeps a state machine per episode: decide() needs the episodes' keys")
        actions = []
        for row, key in zip(observations, keys, strict=True):
            actions.append(step(self.machines[key], decode(row), self.config))
        return np.array(actions)
