"""How each trainable method trains: its environment, its SB3 model, and what its checkpoint keeps.

A method is trainable when its :data:`larl.deciders.REGISTRY` entry names a training algorithm
(``DeciderInfo.algo``, the ``python -m larl.train --algo`` name and the checkpoint's ``method``) and
its :class:`Trainer` (``DeciderInfo.trainer``); :func:`trainer` returns it. ``larl.train`` itself
knows no method:

- :class:`LLMTrainer` (``ppo-llm``, LA-RL): PPO on the LLM actor-critic over the lateral actions,
  the paper's hyper-parameters (:class:`larl.config.PPOConfig`), the LA-RL reward by default;
  its checkpoint keeps θ_train and the heads (not the frozen layers).
- :class:`BaselineTrainer` (``dqn-mlp``, ``dqn-cnn``, ``ppo-mlp``, ``ppo-attention``): an SB3 agent
  on meta-actions with highway-env's reference hyper-parameters and reward (:mod:`larl.baselines`);
  its checkpoint keeps the whole (small) policy.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.monitor import Monitor

from larl.config import PPOConfig
from larl.decision_period import DecisionPeriodEnv
from larl.scenario_mix import ScenarioMix, parse_scenarios
from larl.train_args import TrainArgs


def _mix(args: TrainArgs, **kwargs) -> ScenarioMix:
    overrides = {key: value for key, value in (("vehicles_count", args.vehicles_count),
                                               ("duration", float(args.duration))) if value}
    return ScenarioMix(parse_scenarios(args.scenario), simulator=args.sim, reward=args.reward,
                       planner=args.planner, variant=args.variant or None, **overrides, **kwargs)


# larl.train options (TrainArgs fields) that only some algorithms honour (Trainer.options); another
# algorithm given one of them away from its default is a command-line error
ALGORITHM_OPTIONS = ("model", "trainable_layers", "dtype", "n_steps", "n_epochs", "ent_coef", "gamma", "prompt",
                     "legal_only", "commit_changes", "decision_period", "dwell", "compile", "warm_start")


class Trainer:
    """One training algorithm. ``save_every_update``: checkpoints after every update (PPO) rather
    than every ``larl.train.SAVE_EVERY`` steps (DQN updates at every step)."""

    algo: str
    reward: str  # the default reward (config.REWARDS)
    options: tuple[str, ...] = ()  # the ALGORITHM_OPTIONS it honours
    save_every_update: bool = True
    decision_period: int | None = None  # control steps per decision the algorithm is defined with (None: the
    # --decision-period option's)
    decision_reward: str = "sum"  # the default --decision-reward (config.DECISION_REWARDS)

    def env(self, args: TrainArgs) -> gym.Env:
        raise NotImplementedError

    def model(self, args: TrainArgs, env) -> BaseAlgorithm:
        raise NotImplementedError

    def policy_kwargs(self, args: TrainArgs) -> dict:
        """The policy's construction keywords saved with the checkpoint (empty: none needed)."""
        return {}

    def state_dict(self, policy) -> dict:
        return policy.state_dict()

    def load_state_dict(self, policy, state: dict) -> None:
        policy.load_state_dict(state)

    def on_rollout_start(self, policy) -> None:
        """Called before every rollout, after the previous update."""

    def observation_dim(self) -> int:
        """The size of the observation the method's network takes."""
        raise NotImplementedError

    def check_observation(self, checkpoint: dict, path) -> None:
        """A ``ValueError`` naming the mismatch when ``checkpoint`` was trained on another observation layout."""
        if checkpoint["observation_dim"] != self.observation_dim():
            raise ValueError(f"{path} was trained on observations of size {checkpoint['observation_dim']}, "
                             f"{self.algo} builds {self.observation_dim()}")


class LLMTrainer(Trainer):
    algo, reward, options = "ppo-llm", "larl", ALGORITHM_OPTIONS

    def env(self, args: TrainArgs) -> gym.Env:
        # period 1: one control step a decision
        return Monitor(DecisionPeriodEnv(_mix(args), args.decision_period, args.decision_reward, args.dwell))

    def policy_kwargs(self, args: TrainArgs) -> dict:
        return {"model": args.model or None, "trainable_layers": args.trainable_layers, "dtype": args.dtype,
                "prompt": args.prompt, "legal_only": args.legal_only,
                "commit_changes": args.commit_changes}

    def model(self, args: TrainArgs, env) -> BaseAlgorithm:
        from stable_baselines3 import PPO

        from larl.policy.actor_critic import LLMActorCriticPolicy

        ppo = PPOConfig()
        model = PPO(LLMActorCriticPolicy, env, learning_rate=ppo.learning_rate, n_steps=args.n_steps,
                    batch_size=ppo.batch_size, n_epochs=args.n_epochs, gamma=args.gamma, gae_lambda=ppo.gae_lambda,
                    clip_range=ppo.clip_range, vf_coef=ppo.vf_coef, ent_coef=args.ent_coef,
                    max_grad_norm=ppo.max_grad_norm, policy_kwargs=self.policy_kwargs(args), seed=args.seed,
                    device="cpu", verbose=0)
        if args.compile:
            print(model.policy.compile_backbone())
        return model

    def observation_dim(self) -> int:
        from larl.env import spaces

        return int(np.prod(spaces()[0].shape))  # the TrafficState encoding, read as the prompt

    def state_dict(self, policy) -> dict:
        return policy.trainable_state_dict()

    def load_state_dict(self, policy, state: dict) -> None:
        policy.load_trainable_state_dict(state)

    def on_rollout_start(self, policy) -> None:
        policy.clear_cache()  # the trainable layer changed: cached hidden states are stale


class BaselineTrainer(Trainer):
    # highway-env's reward, as its reference scripts train on, computed once per decision on the state it led to
    reward, decision_reward = "simple", "last"

    def __init__(self, algo: str) -> None:
        from larl.baselines import baseline

        self.algo, self.spec = algo, baseline(algo)
        self.save_every_update = self.spec.algo != "dqn"
        self.decision_period = self.spec.decision_period

    def env(self, args: TrainArgs) -> gym.Env:
        from larl.baselines import BaselineObservation

        decisions = DecisionPeriodEnv(_mix(args, actions="meta"), args.decision_period, args.decision_reward)
        return Monitor(BaselineObservation(decisions, self.spec))

    def observation_dim(self) -> int:
        from larl.baselines import ObservationBuilder

        return int(np.prod(ObservationBuilder(self.spec.observation, self.spec.kinematics).space().shape))

    def model(self, args: TrainArgs, env) -> BaseAlgorithm:
        from larl.baselines import sb3_class

        return sb3_class(self.spec.algo)(self.spec.policy, env, seed=args.seed, device="cpu", verbose=0,
                                         **self.spec.hyperparameters)


def training_algorithms() -> dict[str, str]:
    """Each training algorithm's name (``--algo``) → the registered method (decider) it trains by default."""
    from larl.deciders import REGISTRY

    known: dict[str, str] = {}
    for name, info in REGISTRY.items():
        if info.algo:
            known.setdefault(info.algo, name)  # its first entry: the others are named configurations of it
    return known


def trainer(algo: str) -> Trainer:
    """The :class:`Trainer` of training algorithm ``algo`` (unknown: a ``ValueError`` listing the known)."""
    from larl.deciders import REGISTRY

    known = training_algorithms()
    if algo not in known:
        raise ValueError(f"unknown --algo {algo!r}; known: {', '.join(known)}")
    return REGISTRY[known[algo]].trainer(algo)
