"""The paper's RL baselines (Table II): DQN and PPO agents on highway-env's meta-actions, without a
safety planner, trained with Stable-Baselines3 on highway-env's observations built from the
simulator-neutral state (:mod:`larl.observations`, :mod:`larl.sims.highway_raster`).

``BASELINES`` holds each one's algorithm, observation, SB3 policy and hyper-parameters, those of
highway-env's reference scripts (``scripts/sb3_highway_dqn.py``, ``sb3_highway_dqn_cnn.py``,
``sb3_highway_ppo.py``); the paper gives none. They train on highway-env's own reward
(``reward="simple"``), computed once per decision on the state it led to (``decision_reward="last"``, as
highway-env's ``AbstractEnv.step``), and decide once a second (``Baseline.decision_period``: highway-env's
default policy frequency; idle in the control steps between, :mod:`larl.decision_period`), as those scripts do.
:class:`BaselineObservation` wraps a meta-action :class:`larl.env.LARLEnv` with the observation;
:class:`BaselineDecider` drives a trained one (its observation built from the TrafficState encoding every
decider gets, a frame stack per episode for the raster).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np

from larl.config import SLOW_DECISION_PERIOD
from larl.deciders import EpisodeMemory
from larl.ego_attention import EgoAttentionExtractor
from larl.observations import KinematicsConfig, kinematics
from larl.state import TrafficState, decode


@dataclass(frozen=True)
class Baseline:
    algo: str  # "dqn" or "ppo"
    observation: str  # "kinematics" or "grayscale"
    policy: str  # the SB3 policy class name
    hyperparameters: dict = field(default_factory=dict)
    kinematics: KinematicsConfig = KinematicsConfig()  # the Kinematics observation's options
    # control steps per decision: highway-env's policy_frequency of 1 Hz, the reference scripts' (idle between)
    decision_period: int = SLOW_DECISION_PERIOD


_DQN = {"learning_rate": 5e-4, "buffer_size": 15_000, "learning_starts": 200, "batch_size": 32, "gamma": 0.8,
        "train_freq": 1, "gradient_steps": 1, "target_update_interval": 50}
BASELINES: dict[str, Baseline] = {
    "dqn-mlp": Baseline("dqn", "kinematics", "MlpPolicy", {**_DQN, "policy_kwargs": {"net_arch": [256, 256]}}),
    "dqn-cnn": Baseline("dqn", "grayscale", "CnnPolicy", {**_DQN, "exploration_fraction": 0.7}),
    "ppo-mlp": Baseline("ppo", "kinematics", "MlpPolicy", {
        "learning_rate": 5e-4, "n_steps": 128, "batch_size": 64, "n_epochs": 10, "gamma": 0.8,
        "policy_kwargs": {"net_arch": {"pi": [256, 256], "vf": [256, 256]}}}),
    # sb3_highway_ppo_transformer.py: 10 vehicles with headings, ego attention (64 features, 2 heads)
    "ppo-attention": Baseline("ppo", "kinematics", "MlpPolicy", {
        "learning_rate": 2e-3, "n_steps": 128, "batch_size": 64,
        "policy_kwargs": {"features_extractor_class": EgoAttentionExtractor,
                          "features_extractor_kwargs": {"embedding": (64, 64), "heads": 2}}},
        KinematicsConfig(features=("presence", "x", "y", "vx", "vy", "cos_h", "sin_h"), vehicles_count=10)),
}


class ObservationBuilder:
    """One episode's observation from successive TrafficStates (the raster keeps its frame stack;
    it is drawn for the state's lane count)."""

    def __init__(self, kind: str, kinematics: KinematicsConfig | None = None) -> None:
        if kind not in ("kinematics", "grayscale"):
            raise ValueError(f"unknown observation {kind!r}; known: kinematics, grayscale")
        self.kind = kind
        self.kinematics = kinematics or KinematicsConfig()
        self.raster = None

    def space(self) -> gym.spaces.Box:
        if self.kind == "kinematics":
            config = self.kinematics
            return gym.spaces.Box(-np.inf, np.inf, shape=(config.vehicles_count, len(config.features)),
                                  dtype=np.float32)
        from larl.sims.highway_raster import RasterConfig

        config = RasterConfig()
        return gym.spaces.Box(0, 255, shape=(config.stack_size, *config.observation_shape), dtype=np.uint8)

    def reset(self) -> None:
        if self.raster is not None:
            self.raster.reset()

    def __call__(self, state: TrafficState) -> np.ndarray:
        if self.kind == "kinematics":
            return kinematics(state, self.kinematics)
        if self.raster is None or self.raster.lanes != state.lanes:
            from larl.sims.highway_raster import GrayscaleRaster

            self.raster = GrayscaleRaster(state.lanes)
        return self.raster.observe(state)


class BaselineObservation(gym.ObservationWrapper):
    """A meta-action LARL environment seen through a baseline's observation."""

    def __init__(self, env: gym.Env, spec: Baseline) -> None:
        super().__init__(env)
        self.builder = ObservationBuilder(spec.observation, spec.kinematics)
        self.observation_space = self.builder.space()

    def reset(self, **kwargs):
        self.builder.reset()
        return super().reset(**kwargs)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return self.builder(decode(observation))


def baseline(name: str) -> Baseline:
    if name not in BASELINES:
        raise ValueError(f"unknown baseline {name!r}; known: {', '.join(BASELINES)}")
    return BASELINES[name]


def sb3_class(algo: str):
    from stable_baselines3 import DQN, PPO

    return {"dqn": DQN, "ppo": PPO}[algo]


def build_policy(name: str, observation_space: gym.spaces.Box):
    """The SB3 policy of baseline ``name`` for ``observation_space`` and the five meta-actions (to load
    weights into; no model, no replay buffer)."""
    spec = baseline(name)
    policy_class = sb3_class(spec.algo).policy_aliases[spec.policy]
    return policy_class(observation_space, gym.spaces.Discrete(5), lambda _: 0.0,
                        **spec.hyperparameters.get("policy_kwargs", {}))


class BaselineDecider:
    """A trained baseline (a larl checkpoint whose ``method`` is its name) choosing meta-actions."""

    def __init__(self, checkpoint: Path, observation_space, action_space) -> None:
        from larl.checkpoint import load_checkpoint

        data = load_checkpoint(checkpoint)
        method = data["config"].get("method")
        if method not in BASELINES:
            raise ValueError(f"{checkpoint} is a checkpoint of {method or 'LA-RL'}, not of an RL baseline "
                             f"({', '.join(BASELINES)})")
        if action_space.n != 5:
            raise ValueError("an RL baseline drives meta-actions: evaluate it with the meta-action layer")
        self.name, self.spec = method, BASELINES[method]
        self.builders = EpisodeMemory(lambda: ObservationBuilder(self.spec.observation, self.spec.kinematics))
        from larl.trainers import BaselineTrainer

        BaselineTrainer(method).check_observation(data, checkpoint)
        trained = data["config"].get("args", {}).get("decision_period", 1)  # a run before the option: every step
        if trained != self.spec.decision_period:
            raise ValueError(f"{checkpoint} was trained deciding every {trained} control steps; {method} decides "
                             f"every {self.spec.decision_period} (highway-env's policy frequency)")
        self.policy = build_policy(method, ObservationBuilder(self.spec.observation, self.spec.kinematics).space())
        self.policy.load_state_dict(data["trainable"])
        self.policy.set_training_mode(False)

    def decide(self, observations: np.ndarray, keys: Sequence[Hashable] | None = None) -> np.ndarray:
        keys = keys if keys is not None else [None] * len(observations)
        batch = [self.builders[key](decode(row)) for row, key in zip(observations, keys, strict=True)]
        actions, _ = self.policy.predict(np.stack(batch), deterministic=True)
        return np.asarray(actions)
