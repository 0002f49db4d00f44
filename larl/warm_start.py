"""Warm start (beyond the paper; the ``larl-1hz-flow-warm`` configuration's): before PPO, the LLM actor-critic
imitates a demonstrator decider.

``python -m larl.train --warm-start rule`` runs :func:`warm_start` on the fresh model before its first
rollout (a resumed run has it in its checkpoint):

1. :func:`demonstrations`: the demonstrator drives ``WarmStartConfig.episodes`` episodes of the training
   mix (seeds apart from the protocols'), recording each decision's observation, action and the
   discounted return of the run's reward (γ of the run) from there on;
2. :func:`fit`: what PPO trains, fitted by Adam: θ_train and θ_P to the demonstrator's actions (cross-entropy),
   then θ_V to the returns (squared error), over all its lane changes and a ``keep_fraction`` of its lane-keep
   decisions (it keeps at ~99 % of its 5-Hz decisions: a plain fit never changes); the last tenth of the
   episodes is held out to measure how well the fit generalises;
3. ``warm_start.json`` in the run directory: the demonstrations' counts, the losses per epoch and the
   greedy policy's agreement with the demonstrator (train and held out, per action).

What the fit reaches with ``WarmStartConfig``'s values: its comment in ``larl/config.py``, and the README (Results).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch.nn import functional as F
from tqdm import tqdm

from larl.config import ACTION_KEEP, ACTION_NAMES, PPOConfig, WarmStartConfig
from larl.train_args import TrainArgs

DEMONSTRATIONS = "demonstrations.npz"  # in the run directory (not shipped)
RECORD = "warm_start.json"  # in the run directory (shipped with the checkpoint)
HELD_OUT = 0.1  # share of the demonstration episodes (the last ones) kept out of the fit


@dataclass
class Demonstrations:
    """A demonstrator's decisions: observations (N, obs_dim), actions (N,), discounted returns (N,),
    and each decision's episode index (N,)."""

    observations: np.ndarray
    actions: np.ndarray
    returns: np.ndarray
    episodes: np.ndarray


def discounted_returns(rewards: list[float], gamma: float) -> np.ndarray:
    """Σ_k γ^k r_{t+k} for every t of one episode (no bootstrap past its end)."""
    out, total = np.zeros(len(rewards)), 0.0
    for t in range(len(rewards) - 1, -1, -1):
        total = rewards[t] + gamma * total
        out[t] = total
    return out


# what a demonstration file depends on: the training arguments that shape the demonstrator's episodes, its
# observations (the prompt) and the returns, and the WarmStartConfig fields that choose the episodes (the fit's
# own settings may change and the same file serve)
DRIVEN_BY = ("warm_start", "scenario", "sim", "reward", "planner", "variant", "gamma", "seed", "vehicles_count",
             "duration", "prompt", "legal_only", "commit_changes", "decision_period", "dwell", "decision_reward")
EPISODES_FROM = ("episodes", "seed_offset")


def _request(args: TrainArgs, config: WarmStartConfig) -> str:
    """What a demonstration file was driven with (``DRIVEN_BY``, ``EPISODES_FROM``), as a string."""
    return json.dumps({**{name: getattr(args, name) for name in DRIVEN_BY},
                       **{name: getattr(config, name) for name in EPISODES_FROM}}, sort_keys=True)


def _stored(path: Path, request: str) -> Demonstrations | None:
    """The demonstrations in ``path`` if they were driven as ``request`` asks (else None: drive them again)."""
    try:
        with np.load(path) as data:
            if str(data["request"]) != request:
                return None
            return Demonstrations(**{name: data[name] for name in data.files if name != "request"})
    except (OSError, ValueError, KeyError):  # missing, unreadable or from before the request was kept
        return None


def demonstrations(args: TrainArgs, config: WarmStartConfig, path: Path | None = None) -> Demonstrations:
    """The ``args.warm_start`` decider driving ``config.episodes`` episodes of the run's training mix; kept in
    ``path`` (``.npz``) when given, and read from it when it was driven with the same arguments (a resumed
    warm start drives nothing; a file driven otherwise is driven again and replaced)."""
    request = _request(args, config)
    if path is not None and (stored := _stored(path, request)) is not None:
        return stored
    from larl.deciders import make_decider
    from larl.trainers import trainer

    env = trainer(args.algo).env(args)
    decider = make_decider(args.warm_start, env.observation_space, env.action_space)
    observations, actions, returns, episodes = [], [], [], []
    try:
        for episode in tqdm(range(config.episodes), desc=f"demonstrations ({args.warm_start})", unit="episode"):
            observation, _ = env.reset(seed=args.seed + config.seed_offset + episode)
            rewards, done = [], False
            while not done:
                action = int(decider.decide(observation[None], [episode])[0])
                observations.append(observation)
                actions.append(action)
                observation, reward, terminated, truncated, _ = env.step(action)
                rewards.append(float(reward))
                done = terminated or truncated
            returns.append(discounted_returns(rewards, args.gamma))
            episodes += [episode] * len(rewards)
    finally:
        env.close()
    demos = Demonstrations(np.asarray(observations, dtype=np.float32), np.asarray(actions), np.concatenate(returns),
                           np.asarray(episodes))
    if path is not None:
        tmp = path.with_name(f".{path.name}.tmp.npz")
        np.savez_compressed(tmp, request=np.asarray(request), **asdict(demos))
        tmp.replace(path)
    return demos


def _logits(policy, observations: torch.Tensor) -> torch.Tensor:
    """Action logits (B, 3) of the SB3 actor-critic for a batch of observations (the critic's head is not run)."""
    features = policy.extract_features(observations, policy.features_extractor)
    return policy.action_net(policy.mlp_extractor.forward_actor(features))


def agreement(policy, observations: np.ndarray, actions: np.ndarray, batch_size: int) -> dict[str, float]:
    """Per demonstrated action name, the share of its decisions the greedy policy takes too (NaN: none)."""
    chosen = []
    with torch.no_grad():
        for start in range(0, len(observations), batch_size):
            logits = _logits(policy, torch.as_tensor(observations[start:start + batch_size]))
            chosen.append(logits.argmax(dim=1).numpy())
    chosen = np.concatenate(chosen) if chosen else np.zeros(0, dtype=int)
    return {name: float(np.mean(chosen[actions == a] == a)) if np.any(actions == a) else float("nan")
            for a, name in enumerate(ACTION_NAMES)}


def fit(policy, demos: Demonstrations, config: WarmStartConfig, seed: int) -> dict:
    """Fit the policy's trainable parameters to ``demos`` (module docstring, step 2); what it measured."""
    rng = np.random.default_rng(seed)
    held_out = demos.episodes >= int(np.ceil((1 - HELD_OUT) * config.episodes))
    kept = (demos.actions != ACTION_KEEP) | (rng.random(len(demos.actions)) < config.keep_fraction)
    train, test = np.flatnonzero(kept & ~held_out), np.flatnonzero(kept & held_out)
    extractor, max_cached = policy.features_extractor, policy.features_extractor.max_cached
    extractor.max_cached = max(max_cached, len(train) + len(test))  # the frozen layers run once per decision
    try:
        return _fit_epochs(policy, demos, (train, test), config, rng)
    finally:
        policy.set_training_mode(False)
        policy.clear_cache()
        extractor.max_cached = max_cached


def _value_parameters(policy) -> list[torch.nn.Parameter]:
    """θ_V: the critic's own MLP and output layer (the trainable backbone layer is the actor's and the critic's)."""
    return [*policy.mlp_extractor.value_net.parameters(), *policy.value_net.parameters()]


def _fit_epochs(policy, demos: Demonstrations, split: tuple[np.ndarray, np.ndarray], config: WarmStartConfig,
                rng: np.random.Generator) -> dict:
    """:func:`fit`'s Adam epochs over the ``split`` (train, held-out indices) and the agreement it reaches: first
    θ_train and θ_P on the actions (cross-entropy), then θ_V alone on the returns (squared error). One joint loss
    does not learn the actions: the returns' squared error (~5 per decision, and its gradient, larger still) fills
    the clipped gradient norm (``max_grad_norm``), so the actions' share of each step is a sliver (README)."""
    train, test = split
    observations = torch.as_tensor(demos.observations)
    actions, returns = torch.as_tensor(demos.actions), torch.as_tensor(demos.returns, dtype=torch.float32)
    value_parameters = _value_parameters(policy)
    value_ids = {id(parameter) for parameter in value_parameters}
    action_parameters = [q for q in policy.trainable_parameters() if id(q) not in value_ids]

    def action_loss(batch):
        return F.cross_entropy(_logits(policy, observations[batch]), actions[batch])

    def value_loss(batch):
        with torch.no_grad():  # θ_train is the actor's now: the critic reads its features, as they are
            features = policy.extract_features(observations[batch], policy.features_extractor)
        values = policy.value_net(policy.mlp_extractor.forward_critic(features)).flatten()
        return F.mse_loss(values, returns[batch])

    policy.set_training_mode(True)
    losses = [{"action": a, "value": v} for a, v in zip(
        _adam_epochs(action_parameters, action_loss, train, config, rng, "imitation (actions)"),
        _adam_epochs(value_parameters, value_loss, train, config, rng, "imitation (returns)"), strict=True)]
    policy.set_training_mode(False)
    return {"losses_per_epoch": losses,
            "agreement_train": agreement(policy, demos.observations[train], demos.actions[train], config.batch_size),
            "agreement_held_out": agreement(policy, demos.observations[test], demos.actions[test], config.batch_size)}


def _adam_epochs(parameters: list[torch.nn.Parameter], loss_of, train: np.ndarray, config: WarmStartConfig,
                 rng: np.random.Generator, desc: str) -> list[float]:
    """``config.epochs`` Adam passes over ``train`` in minibatches, minimising ``loss_of(batch)`` in ``parameters``
    (gradient norm clipped as PPO clips it); the mean loss of each epoch."""
    optimizer = torch.optim.Adam(parameters, lr=config.learning_rate)
    means = []
    for _ in tqdm(range(config.epochs), desc=desc, unit="epoch"):
        order, total = rng.permutation(train), 0.0
        for start in range(0, len(order), config.batch_size):
            batch = order[start:start + config.batch_size]
            loss = loss_of(batch)
            optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(parameters, PPOConfig.max_grad_norm)
            optimizer.step()
            total += loss.item() * len(batch)
        means.append(total / max(len(order), 1))
    return means


def warm_start(policy, args: TrainArgs, out: Path, config: WarmStartConfig | None = None) -> dict:
    """Demonstrations of ``args.warm_start`` and the fit of ``policy`` to them; written to
    ``out/warm_start.json`` and returned."""
    config, started = config or WarmStartConfig(), time.perf_counter()
    demos = demonstrations(args, config, out / DEMONSTRATIONS)
    counts = {name: int(np.sum(demos.actions == a)) for a, name in enumerate(ACTION_NAMES)}
    record = {"demonstrator": args.warm_start, "config": asdict(config), "decisions": counts,
              "episodes": config.episodes, **fit(policy, demos, config, args.seed),
              "minutes": round((time.perf_counter() - started) / 60, 1)}
    (out / RECORD).write_text(json.dumps(record, indent=2) + "\n")
    return record
