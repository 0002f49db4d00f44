"""Deciders: batched maps from observations to the lateral action {0 left, 1 keep, 2 right}.

Registered by name in :data:`REGISTRY` (:func:`make_decider` builds one; evaluation, the safety
suite, the report and training take names, labels, defaults and needs from it; a trained method's
entry names its training algorithm and :class:`larl.trainers.Trainer`, which ``larl.train --algo``
and the checkpoint checks use):

- ``larl``: the LLM actor-critic from a checkpoint (greedy action, one batched model call);
- ``larl-plus``: the same, trained with a change the paper does not make (``DeciderInfo.training``:
  γ = ``LONG_HORIZON_GAMMA``, the paper's 5-s discount horizon at its 5-Hz decisions), a named
  configuration with its own checkpoints and rows, never passed off as the paper's; both refuse a
  checkpoint trained with a warm start (``larl.train --warm-start``, :mod:`larl.warm_start`);
- ``larl-legal``: LA-RL+ that also reads the ``informed`` prompt (front TTCs, the legal actions) and
  chooses among the legal actions only (``legal_only``: an action that changes nothing has probability
  0), so lane keep is a choice of its own wherever a change is possible;
- ``larl-commit``: LA-RL+ legal that cannot abort its own changes (``commit_changes``: during a change
  lane keep is its only action; the planner still aborts a change into a blocked lane), so a sampled
  abort never cuts a change short in training;
- ``larl-1hz``: LA-RL+ commit deciding once a second (``decision_period``: lane keep in the planner steps
  between, :mod:`larl.decision_period`) with the paper's γ = 0.8, the 5-s horizon at that rate;
- ``larl-1hz-long``: LA-RL 1 Hz with γ = ``SLOW_LONG_HORIZON_GAMMA``, a 10-s horizon;
- ``larl-1hz-16k``: LA-RL 1 Hz trained for ``SLOW_DOUBLE_BUDGET_TIMESTEPS`` decisions, twice its budget;
- ``larl-1hz-dwell``: LA-RL 1 Hz whose decisions cannot start a lateral move within ``min_change_interval`` of
  the ego's last one (``dwell``, :class:`larl.decision_period.LateralDwell`): the moves R_exploration pays −r_exp as
  too soon do not happen, in training and in evaluation;
- ``larl-1hz-dwell-pull-out``: LA-RL 1 Hz dwell trained (and evaluated) on the pull-out planner
  (:class:`larl.config.PlannerConfig`: a car's steering at low speed and a queue gap), where a stopped ego
  can steer round a stopped vehicle;
- ``larl-1hz-room``: LA-RL 1 Hz dwell pull-out trained with the ``larl-room`` reward (:class:`larl.reward.RoomReward`:
  R_exploration pays +r_exp only for a change toward a lane with more room ahead, −r_exp for another);
- ``larl-1hz-flow``: the same with the ``larl-flow`` reward (:class:`larl.reward.FlowReward`: a change toward more
  room into slower traffic ahead earns −r_exp too);
- ``larl-1hz-flow-warm``: LA-RL 1 Hz flow whose policy imitates the rule decider before PPO (``warm_start``,
  :mod:`larl.warm_start`; at 1-Hz decisions the rule's changes are five times as dense as at 5 Hz);
- ``keep``: always lane keep (the planner alone, car-following);
- ``rule``: a gap-acceptance overtaking rule — when the leader in the ego's lane is within
  ``RuleConfig.lookahead`` and slower than the ego, change to the adjacent lane (left first) whose
  leader is farther than ``front_gap`` and whose follower is farther behind than ``rear_gap``
  (:class:`larl.config.RuleConfig`); otherwise keep. Lanes are occupied by bodies, not centres: a vehicle
  straddling two lanes (changing) occupies both. A rule baseline in the spirit of the paper's FSM
  systems;
- ``so-dm``, ``drb-fsm``: the paper's rule-based baselines (:mod:`larl.so_dm`, :mod:`larl.drb_fsm`),
  on the planner without slack;
- ``llm-zero-shot``: SmolLM2 answering the LA-RL prompt without training (:mod:`larl.zero_shot`).

``decide(observations, keys)`` gets, with each batch, a key per row that names its episode, so a
decider with memory (a state machine) keeps one memory per episode; the others ignore it.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from larl.config import (
    ACTION_KEEP,
    ACTION_LEFT,
    ACTION_RIGHT,
    LONG_HORIZON_GAMMA,
    SLOW_DECISION_PERIOD,
    SLOW_DOUBLE_BUDGET_TIMESTEPS,
    SLOW_LONG_HORIZON_GAMMA,
    PPOConfig,
    RewardConfig,
    RuleConfig,
)
from larl.decision_period import PeriodicDecider
from larl.reward import longitudinal_gap_ttc
from larl.state import TrafficState, decode
from larl.train_args import TrainArgs

LEGACY_METHOD = "ppo-llm"  # the method of checkpoints that predate recording it (LA-RL's)
MAX_EPISODES = 4096  # episodes a decider with memory remembers at once (the oldest are forgotten first)


class Decider(Protocol):
    """Maps observations to lateral actions. One that decides at some steps only is a
    :class:`larl.decision_period.PeriodicDecider` (:func:`decided_rows` says which rows were decisions)."""

    name: str

    def decide(self, observations: np.ndarray, keys: Sequence[Hashable] | None = None) -> np.ndarray:
        """Actions (B,) for observations (B, obs_dim); ``keys`` (B,) name each row's episode."""


class EpisodeMemory(dict):
    """Per-episode state of a decider with memory, by episode key; at most MAX_EPISODES are kept
    (the oldest forgotten first)."""

    def __init__(self, make: Callable[[], object]) -> None:
        super().__init__()
        self.make = make

    def __missing__(self, key: Hashable):
        if len(self) >= MAX_EPISODES:
            self.pop(next(iter(self)))
        self[key] = value = self.make()
        return value


def decided_rows(decider: Decider, rows: int) -> np.ndarray:
    """The rows (rows,) of ``decider``'s last call that were decisions: all, unless it decides periodically."""
    if isinstance(decider, PeriodicDecider):
        return decider.last_decided
    return np.ones(rows, dtype=bool)


class KeepDecider:
    name = "keep"

    def decide(self, observations: np.ndarray, keys: Sequence[Hashable] | None = None) -> np.ndarray:
        return np.full(len(observations), ACTION_KEEP)


class StateRuleDecider:
    """A memoryless decider written as ``action(state)`` on the decoded :class:`TrafficState`."""

    name = "state-rule"

    def decide(self, observations: np.ndarray, keys: Sequence[Hashable] | None = None) -> np.ndarray:
        return np.array([self.action(decode(row)) for row in observations])

    @staticmethod
    def action(state: TrafficState) -> int:
        raise NotImplementedError


class RuleDecider(StateRuleDecider):
    name = "rule"
    config = RuleConfig()

    @classmethod
    def action(cls, state: TrafficState) -> int:
        ego, config = state.ego, cls.config
        lane = state.lane_of(ego.y)
        if state.changing:
            return ACTION_KEEP  # a change is under way: lane keep continues it
        leader = state.leader(lane, occupancy=True)
        if leader is None or longitudinal_gap_ttc(ego, leader)[0] > config.lookahead or leader.vx >= ego.vx:
            return ACTION_KEEP
        for action, target in ((ACTION_LEFT, lane - 1), (ACTION_RIGHT, lane + 1)):
            if not 0 <= target < state.lanes:
                continue
            # a vehicle occupies every lane its body overlaps (a changing one, two)
            ahead, behind = state.leader(target, occupancy=True), state.follower(target, occupancy=True)
            if (ahead is None or ahead.x - ego.x > config.front_gap) and \
                    (behind is None or ego.x - behind.x > config.rear_gap):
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

    def decide(self, observations: np.ndarray, keys: Sequence[Hashable] | None = None) -> np.ndarray:
        self.policy.clear_cache()  # every observation is new while driving
        return np.argmax(self.policy.action_probabilities(np.asarray(observations)), axis=1)


@dataclass(frozen=True)
class DeciderInfo:
    """A registered decider: how to build it and what it needs."""

    label: str  # its name in tables
    build: Callable[..., Decider]  # (observation_space, action_space, checkpoint, compile) -> Decider
    checkpoint: bool = False  # needs a trained checkpoint (--checkpoint)
    llm: bool = False  # runs the language model (--compile applies)
    planner: str = "slack"  # the planner variant it is defined with (evaluation's default)
    actions: str = "lateral"  # its action layer (larl.action_layers): lateral decisions, or meta-actions
    algo: str | None = None  # its training algorithm (larl.train --algo, the checkpoint's method); None: not trained
    trainer: Callable[[str], object] | None = None  # algo -> its larl.trainers.Trainer
    # the training options (TrainArgs fields) that define this configuration of its algo:
    # ``larl.train --method`` applies them, and a checkpoint trained otherwise is refused
    training: dict[str, object] = field(default_factory=dict)

    @property
    def planner_only(self) -> bool:
        """The planner behind a fixed rule on lateral decisions, no model, no checkpoint (lane keep, the
        rule decider, SO-DM, DRB-FSM): what ``larl.train --warm-start`` imitates."""
        return not self.checkpoint and not self.llm and self.actions == "lateral"


def _policy(observation_space, action_space, checkpoint: Path | None, compile: bool) -> Decider:
    if checkpoint is None:
        raise ValueError("the larl decider needs a checkpoint")
    decider = PolicyDecider(Path(checkpoint), observation_space, action_space, compile)
    trained_with = decider.policy.trained_with  # a run before an option: the paper's (every step, no dwell)
    period, dwell = trained_with.get("decision_period", 1), trained_with.get("dwell", 0.0)
    return decider if period == 1 and not dwell else PeriodicDecider(decider, period, dwell)


def _zero_shot(observation_space, action_space, checkpoint: Path | None, compile: bool) -> Decider:
    from larl.zero_shot import ZeroShotDecider

    return ZeroShotDecider(observation_space, compile=compile)


def _so_dm(*_args) -> Decider:
    from larl.so_dm import SODMDecider

    return SODMDecider()


def _drb_fsm(*_args) -> Decider:
    from larl.drb_fsm import DRBFSMDecider

    return DRBFSMDecider()


def _baseline(observation_space, action_space, checkpoint: Path | None, compile: bool) -> Decider:
    from larl.baselines import BaselineDecider

    if checkpoint is None:
        raise ValueError("an RL baseline needs a checkpoint")
    decider = BaselineDecider(Path(checkpoint), observation_space, action_space)
    return PeriodicDecider(decider, decider.spec.decision_period)


def _llm_trainer(algo: str):
    from larl.trainers import LLMTrainer

    return LLMTrainer()


def _baseline_trainer(algo: str):
    from larl.trainers import BaselineTrainer

    return BaselineTrainer(algo)


def _baseline_info(label: str, algo: str) -> DeciderInfo:
    return DeciderInfo(label, _baseline, checkpoint=True, actions="meta", algo=algo, trainer=_baseline_trainer)


# the paper's prompt and three-way choice, no warm start
PAPER_POLICY = {"prompt": "paper", "legal_only": False, "commit_changes": False, "warm_start": "", "decision_period": 1}
LEGAL_POLICY = {"gamma": LONG_HORIZON_GAMMA, "prompt": "informed", "legal_only": True, "warm_start": "",
                "decision_period": 1}
# LA-RL+ commit deciding once a second (the 1-Hz configurations set their own γ)
SLOW_POLICY = {**LEGAL_POLICY, "commit_changes": True, "decision_period": SLOW_DECISION_PERIOD}


def _slow_info(name: str, gamma: float, timesteps: int | None = None, dwell: float = 0.0,
               planner: str = "slack", reward: str = "", warm_start: str = "") -> DeciderInfo:
    """A 1-Hz configuration (``SLOW_POLICY``) named ``LA-RL 1 Hz<name>``, trained with discount ``gamma`` and,
    where given, for ``timesteps`` decisions (a part of its definition then), with a ``dwell`` [s], on a
    planner variant other than the paper's (trained and evaluated on it), with a ``reward`` other than LA-RL's
    and imitating a ``warm_start`` decider before PPO."""
    budget = {} if timesteps is None else {"timesteps": timesteps}
    own_planner = {} if planner == "slack" else {"planner": planner}
    own_reward = {"reward": reward} if reward else {}
    label = f"decisions every 1 s, γ = {gamma:g}, informed prompt, no aborts" + (
        f", {timesteps:,} decisions" if budget else "") + (f", no move within {dwell:g} s of the last" if dwell else "")
    label += f", the {planner} planner" if own_planner else ""
    label += f", the {reward} reward" if own_reward else ""
    label += f", imitating the {warm_start} decider before PPO" if warm_start else ""
    return DeciderInfo(f"LA-RL 1 Hz{name} ({label})", _policy, checkpoint=True, llm=True, planner=planner,
                       algo="ppo-llm", trainer=_llm_trainer,
                       training={**SLOW_POLICY, "gamma": gamma, "dwell": dwell, **budget, **own_planner, **own_reward,
                                 "warm_start": warm_start})


REGISTRY: dict[str, DeciderInfo] = {
    "larl": DeciderInfo("LA-RL", _policy, checkpoint=True, llm=True, algo="ppo-llm", trainer=_llm_trainer,
                        training={"gamma": PPOConfig.gamma, **PAPER_POLICY}),
    "larl-plus": DeciderInfo(f"LA-RL+ (γ = {LONG_HORIZON_GAMMA:g})", _policy, checkpoint=True, llm=True,
                             algo="ppo-llm", trainer=_llm_trainer,
                             training={"gamma": LONG_HORIZON_GAMMA, **PAPER_POLICY}),
    "larl-legal": DeciderInfo(f"LA-RL+ legal (γ = {LONG_HORIZON_GAMMA:g}, informed prompt, legal actions only)",
                              _policy, checkpoint=True, llm=True, algo="ppo-llm", trainer=_llm_trainer,
                              training={**LEGAL_POLICY, "commit_changes": False}),
    "larl-commit": DeciderInfo(f"LA-RL+ commit (γ = {LONG_HORIZON_GAMMA:g}, informed prompt, no aborts)", _policy,
                               checkpoint=True, llm=True, algo="ppo-llm", trainer=_llm_trainer,
                               training={**LEGAL_POLICY, "commit_changes": True}),
    "larl-1hz": _slow_info("", PPOConfig.gamma),
    "larl-1hz-long": _slow_info(" long", SLOW_LONG_HORIZON_GAMMA),
    "larl-1hz-16k": _slow_info(" 16k", PPOConfig.gamma, SLOW_DOUBLE_BUDGET_TIMESTEPS),
    "larl-1hz-dwell": _slow_info(" dwell", PPOConfig.gamma, dwell=RewardConfig.min_change_interval),
    "larl-1hz-dwell-pull-out": _slow_info(" dwell pull-out", PPOConfig.gamma, dwell=RewardConfig.min_change_interval,
                                          planner="pull-out"),
    "larl-1hz-room": _slow_info(" room", PPOConfig.gamma, dwell=RewardConfig.min_change_interval, planner="pull-out",
                                reward="larl-room"),
    "larl-1hz-flow": _slow_info(" flow", PPOConfig.gamma, dwell=RewardConfig.min_change_interval, planner="pull-out",
                                reward="larl-flow"),
    "larl-1hz-flow-warm": _slow_info(" flow warm", PPOConfig.gamma, dwell=RewardConfig.min_change_interval,
                                     planner="pull-out", reward="larl-flow", warm_start="rule"),
    "keep": DeciderInfo("Lane keep + MPC", lambda *_: KeepDecider()),
    "rule": DeciderInfo("Rule (gap acceptance) + MPC", lambda *_: RuleDecider()),
    "so-dm": DeciderInfo("SO-DM System", _so_dm, planner="hard"),
    "drb-fsm": DeciderInfo("DRB-FSM System", _drb_fsm, planner="hard"),
    "llm-zero-shot": DeciderInfo("LLM zero-shot + MPC", _zero_shot, llm=True),
    "dqn-mlp": _baseline_info("DQN (MLP)", "dqn-mlp"),
    "dqn-cnn": _baseline_info("DQN (CNN)", "dqn-cnn"),
    "ppo-mlp": _baseline_info("PPO (MLP)", "ppo-mlp"),
    "ppo-attention": _baseline_info("PPO (Attention)", "ppo-attention"),
}
DECIDERS = tuple(REGISTRY)


def decider_info(name: str) -> DeciderInfo:
    """The registry entry of ``name`` (an unknown name is a ``ValueError`` listing the known ones)."""
    if name not in REGISTRY:
        raise ValueError(f"unknown decider {name!r}; known: {', '.join(DECIDERS)}")
    return REGISTRY[name]


def check_decider_checkpoint(name: str, path: Path) -> dict:
    """The checkpoint at ``path``, loaded and checked to belong to decider ``name`` (a missing or corrupt
    file, another method's checkpoint or another observation layout: a clear error)."""
    from larl.checkpoint import load_checkpoint

    info = decider_info(name)
    if info.algo is None:
        raise ValueError(f"the {name} decider is not trained: it takes no checkpoint")
    checkpoint = load_checkpoint(path)
    method = checkpoint["config"].get("method", LEGACY_METHOD)
    if method != info.algo:
        raise ValueError(f"{path} is a checkpoint of {method}, not of the {name} decider")
    info.trainer(info.algo).check_observation(checkpoint, path)
    for option, value in trained_differently(info, checkpoint["config"].get("args", {})).items():
        raise ValueError(f"{path} was trained with {option} = {value}; the {name} decider is defined with "
                         f"{option} = {info.training[option]}")  # the first mismatch
    return checkpoint


def trained_differently(info: DeciderInfo, args: dict) -> dict[str, object]:
    """The options of ``info.training`` that a run's saved ``args`` (``TrainArgs`` as a dict)
    set otherwise, with their saved values (an option the args predate: its default)."""
    defaults = TrainArgs()
    saved = {option: args.get(option, getattr(defaults, option)) for option in info.training}
    return {option: value for option, value in saved.items() if value != info.training[option]}


def decider_label(name: str) -> str:
    """A decider's name in tables (an unregistered name, as it is)."""
    return REGISTRY[name].label if name in REGISTRY else name


def make_decider(name: str, observation_space, action_space, checkpoint: Path | None = None,
                 compile: bool = False) -> Decider:
    """The registered decider ``name`` (one that needs a checkpoint gets ``checkpoint``; ``compile``
    compiles a language model's frozen layers)."""
    return decider_info(name).build(observation_space, action_space, checkpoint, compile)
