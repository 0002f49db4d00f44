"""Lateral decisions at a lower rate than the planner runs (beyond the paper: its decisions are at 5 Hz).

With a decision period of k control steps the policy decides at steps 0, k, 2k, … of an episode and
lane keep is applied in between (lane keep continues a change under way, :mod:`larl.planner.reference`),
so one decision starts a change that the planner then carries out over the next 0.2-s steps; the MPC-DCBF
planner still runs at every control step. k = 1 is the paper's (every step a decision).

- training: :class:`DecisionPeriodEnv` wraps an env so that one ``step`` is one decision: k control steps,
  ending early when the episode does, their rewards (and each reward component, ``info["rewards"]``) summed or,
  as highway-env computes its reward once per decision on the state the decision led to, the last step's
  (``DECISION_REWARDS``);
- evaluation: :class:`PeriodicDecider` wraps a decider so that each episode (its key) is decided at every
  k-th call and kept in its lane otherwise, while the evaluation still records every control step.

Both follow :func:`decides_at`, the one definition of when a decision is taken, and both can hold a *dwell*
(beyond the paper, :class:`LateralDwell`): no lateral move (a change, an abort) starts within ``dwell`` seconds of
the ego's previous one; a decision that asks for one then is lane keep.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence

import gymnasium as gym
import numpy as np

from larl.config import ACTION_KEEP, CONTROL_STEP, DECISION_REWARDS
from larl.reward import within_interval
from larl.state import decode

DWELL_MARGIN = 1e-6  # [s] a move exactly ``dwell`` after the previous one is held too (float sums of Δt)


def add_counts(totals: dict[str, float], values: dict[str, float]) -> None:
    """Add each named value (a reward component, a count of lateral moves) to ``totals`` in place."""
    for name, value in values.items():
        totals[name] = totals.get(name, 0.0) + float(value)


def decides_at(step: int, period: int) -> bool:
    """Whether the policy decides at control step ``step`` (0-based, within an episode) for ``period``."""
    return step % period == 0


def check_period(period: int) -> int:
    """``period`` as an int ≥ 1 (a ``ValueError`` otherwise)."""
    if int(period) != period or period < 1:
        raise ValueError(f"decision period {period!r}: expected a whole number of control steps >= 1")
    return int(period)


def check_dwell(dwell: float) -> float:
    """``dwell`` [s] as a float ≥ 0 (a ``ValueError`` otherwise)."""
    if not math.isfinite(dwell) or dwell < 0:
        raise ValueError(f"dwell {dwell!r}: expected a finite number of seconds >= 0")
    return float(dwell)


class LateralDwell:
    """The ego's last lateral move, and :meth:`hold`, which turns a request for a move into lane keep while one would
    start less than ``dwell`` [s] after it: the moves the reward pays −r_exp as too soon do not happen (with ``dwell``
    = ``RewardConfig.min_change_interval``). A move (the :class:`larl.reward.ExplorationTerm` times a change started
    and one aborted) is a request let through — the planner may abort the change at once, leaving the target lane as
    it was — or, read from successive observations, a change of the target lane (the planner's abort mid-change)."""

    def __init__(self, dwell: float) -> None:
        self.dwell = check_dwell(dwell)
        self._target: int | None = None  # the last observation's target lane (None: none seen yet)
        self._time = 0.0  # [s] the last observation's time
        self._last_move = -math.inf  # [s] the end of the control step of the last move

    def observe(self, observation: np.ndarray, first: bool = False) -> None:
        """Read the observation after a control step (``first``: an episode's first, after a reset)."""
        state = decode(observation)
        if first:
            self._last_move = -math.inf
        elif state.target_lane != self._target:
            self._last_move = state.time
        self._target, self._time = state.target_lane, state.time

    def hold(self, action: int) -> int:
        """``action`` for the next control step: lane keep in place of a move that would start too soon."""
        if action == ACTION_KEEP:
            return action
        step_end = self._time + CONTROL_STEP
        if within_interval(step_end, self._last_move, self.dwell + DWELL_MARGIN):
            return ACTION_KEEP
        self._last_move = step_end
        return action


class DecisionPeriodEnv(gym.Wrapper):
    """One ``step`` = one decision: the action, then lane keep, for ``period`` control steps (fewer when
    the episode ends). Reward, and ``info["rewards"]`` per component: the steps' sum (``reward="sum"``) or
    the last step's (``"last"``); ``info``: the last step's, ``unsolvable`` true when any step's QP was,
    ``lateral`` the steps' lateral moves summed (counts, whatever the reward). ``dwell`` [s] > 0: a
    :class:`LateralDwell` holds the decisions' moves."""

    def __init__(self, env: gym.Env, period: int, reward: str = "sum", dwell: float = 0.0) -> None:
        super().__init__(env)
        if reward not in DECISION_REWARDS:
            raise ValueError(f"unknown decision reward {reward!r}; known: {', '.join(DECISION_REWARDS)}")
        self.period, self.summed = check_period(period), reward == "sum"
        self.dwell = LateralDwell(dwell) if check_dwell(dwell) else None

    def reset(self, **kwargs):
        observation, info = self.env.reset(**kwargs)
        if self.dwell:
            self.dwell.observe(observation, first=True)
        return observation, info

    def step(self, action):
        total, sums, moves, unsolvable = 0.0, {}, {}, False
        for step in range(self.period):
            chosen = action if decides_at(step, self.period) else ACTION_KEEP
            observation, reward, terminated, truncated, info = self.env.step(
                self.dwell.hold(chosen) if self.dwell else chosen)
            if self.dwell:
                self.dwell.observe(observation)
            if not self.summed:
                total, sums = 0.0, {}
            total += reward
            add_counts(sums, info.get("rewards", {}))
            add_counts(moves, info.get("lateral", {}))
            unsolvable |= bool(info.get("unsolvable", False))
            if terminated or truncated:
                break
        return observation, total, terminated, truncated, {**info, "rewards": sums, "lateral": moves,
                                                           "unsolvable": unsolvable}


class PeriodicDecider:
    """``inner`` deciding each episode at every ``period``-th call for it (counted per key), lane keep
    otherwise; only the rows due are passed to ``inner``. ``last_decided``: the last call's rows that
    were decisions (the evaluation's step logs and per-decision metrics use it). ``dwell`` [s] > 0: a
    :class:`LateralDwell` per episode holds its moves (the one :class:`DecisionPeriodEnv` holds in training)."""

    def __init__(self, inner, period: int, dwell: float = 0.0) -> None:
        from larl.deciders import EpisodeMemory

        self.inner, self.period, self.dwell = inner, check_period(period), check_dwell(dwell)
        self.name = inner.name
        self._calls = EpisodeMemory(lambda: [0])  # per episode key: control steps decided so far
        self._dwells = EpisodeMemory(lambda: LateralDwell(self.dwell))
        self.last_decided: np.ndarray | None = None

    def decide(self, observations: np.ndarray, keys: Sequence[Hashable] | None = None) -> np.ndarray:
        if keys is None:
            raise ValueError("a decider with a decision period needs each row's episode key")
        observations = np.asarray(observations)
        counters = [self._calls[key] for key in keys]
        due = np.array([decides_at(counter[0], self.period) for counter in counters], dtype=bool)
        self.last_decided = due
        actions = np.full(len(observations), ACTION_KEEP)
        if due.any():
            due_keys = [key for key, is_due in zip(keys, due, strict=True) if is_due]
            actions[due] = self.inner.decide(observations[due], due_keys)
        if self.dwell:
            for i, (key, counter) in enumerate(zip(keys, counters, strict=True)):
                dwell = self._dwells[key]
                dwell.observe(observations[i], first=counter[0] == 0)
                actions[i] = dwell.hold(int(actions[i]))
        for counter in counters:
            counter[0] += 1
        return actions
