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

Both follow :func:`decides_at`, the one definition of when a decision is taken.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence

import gymnasium as gym
import numpy as np

from larl.config import ACTION_KEEP, DECISION_REWARDS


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


class DecisionPeriodEnv(gym.Wrapper):
    """One ``step`` = one decision: the action, then lane keep, for ``period`` control steps (fewer when
    the episode ends). Reward, and ``info["rewards"]`` per component: the steps' sum (``reward="sum"``) or
    the last step's (``"last"``); ``info``: the last step's, ``unsolvable`` true when any step's QP was,
    ``lateral`` the steps' lateral moves summed (counts, whatever the reward)."""

    def __init__(self, env: gym.Env, period: int, reward: str = "sum") -> None:
        super().__init__(env)
        if reward not in DECISION_REWARDS:
            raise ValueError(f"unknown decision reward {reward!r}; known: {', '.join(DECISION_REWARDS)}")
        self.period, self.summed = check_period(period), reward == "sum"

    def step(self, action):
        total, sums, moves, unsolvable = 0.0, {}, {}, False
        for step in range(self.period):
            observation, reward, terminated, truncated, info = self.env.step(action if decides_at(step, self.period)
                                                                             else ACTION_KEEP)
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
    were decisions (the evaluation's step logs and per-decision metrics use it)."""

    def __init__(self, inner, period: int) -> None:
        from larl.deciders import EpisodeMemory

        self.inner, self.period = inner, check_period(period)
        self.name = inner.name
        self._calls = EpisodeMemory(lambda: [0])  # per episode key: control steps decided so far
        self.last_decided: np.ndarray | None = None

    def decide(self, observations: np.ndarray, keys: Sequence[Hashable] | None = None) -> np.ndarray:
        if keys is None:
            raise ValueError("a decider with a decision period needs each row's episode key")
        counters = [self._calls[key] for key in keys]
        due = np.array([decides_at(counter[0], self.period) for counter in counters], dtype=bool)
        self.last_decided = due
        for counter in counters:
            counter[0] += 1
        actions = np.full(len(observations), ACTION_KEEP)
        if due.any():
            due_keys = [key for key, is_due in zip(keys, due, strict=True) if is_due]
            actions[due] = self.inner.decide(np.asarray(observations)[due], due_keys)
        return actions
