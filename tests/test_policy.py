"""LLM actor-critic on the real SmolLM2 weights: split, equivalence of the fast path, checkpoints."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from larl.checkpoint import load_checkpoint, save_checkpoint
from larl.env import LARLEnv
from larl.policy.actor_critic import LLMActorCriticPolicy, load_policy
from larl.policy.backbone import Backbone
from larl.policy.reference import load_model, reference_features
from larl.policy.weights import DecoderShape
from larl.state import encode
from tests.conftest import SHAPE, scene, small_llama_weights, vehicle

STATES = [
    scene(vehicle(100.0, 1, vx=24.6, vid=0), vehicle(137.0, 1, vx=22.2, vid=1), vehicle(80.0, 1, vid=2)),
    scene(vehicle(50.0, 0, vx=20.0, vid=0), vehicle(67.0, 0, vx=22.0, vid=1), vehicle(40.0, 1, vid=2),
          vehicle(110.0, 1, vx=28.0, vid=3), target_lane=1),
    scene(vehicle(10.0, 2, vx=29.0, vid=0), lanes=4),
]


@pytest.fixture(scope="module")
def env():
    environment = LARLEnv("lane-3-density-1.0", vehicles_count=1)
    yield environment
    environment.close()


@pytest.fixture(scope="module")
def hf_model():
    return load_model()


def make_policy(env, **kwargs) -> LLMActorCriticPolicy:
    return LLMActorCriticPolicy(env.observation_space, env.action_space, lambda _: 5e-4, **kwargs)


@pytest.fixture(scope="module")
def policy(env):
    return make_policy(env, dtype="float32")


def observations(env) -> np.ndarray:
    return np.stack([encode(s, env.config.observation.max_vehicles) for s in STATES]).astype(np.float32)


def test_only_the_top_layer_and_heads_train_and_sb3_init_leaves_the_backbone_alone(policy, hf_model):
    backbone = policy.features_extractor.backbone
    assert backbone.n_frozen == 29 and len(backbone.trainable) == 1
    layers = hf_model.model.layers
    top = layers[29]
    torch.testing.assert_close(backbone.trainable[0].gate_up.data,
                               torch.cat([top.mlp.gate_proj.weight, top.mlp.up_proj.weight]), rtol=0, atol=0)
    first = layers[0].self_attn
    torch.testing.assert_close(backbone.frozen[0].qkv.data, torch.cat(
        [first.q_proj.weight, first.k_proj.weight, first.v_proj.weight]), rtol=0, atol=0)
    assert not any(p.requires_grad for p in backbone.frozen.parameters()) and not backbone.embed.weight.requires_grad
    trainable = policy.trainable_parameters()
    in_optimizer = [p for group in policy.optimizer.param_groups for p in group["params"]]
    assert len(in_optimizer) == len(trainable) and all(p.requires_grad for p in in_optimizer)
    n_top = sum(p.numel() for p in backbone.trainable.parameters()) + backbone.final_norm.numel()
    n_heads = sum(p.numel() for m in (policy.mlp_extractor, policy.action_net, policy.value_net)
                  for p in m.parameters())
    assert sum(p.numel() for p in trainable) == n_top + n_heads


def test_cached_last_token_path_equals_the_plain_full_forward(env, policy, hf_model):
    """fp32: the prefix cache, suffix-only frozen pass and last-token top layer change nothing."""
    extractor = policy.features_extractor
    prompts = [extractor.template.full(s) for s in STATES]
    reference = reference_features(hf_model, extractor.tokenizer, prompts)
    obs = torch.as_tensor(observations(env))
    fast = extractor(obs)
    torch.testing.assert_close(fast, reference, rtol=0, atol=1e-3)
    again = extractor(obs)  # memoised frozen activations
    torch.testing.assert_close(again, fast, rtol=0, atol=0)


def test_bf16_frozen_layers_give_the_same_decisions_within_tolerance(env, policy):
    fast = make_policy(env, dtype="bfloat16")
    fast.load_trainable_state_dict(policy.trainable_state_dict())
    obs = observations(env)
    p32, p16 = policy.action_probabilities(obs), fast.action_probabilities(obs)
    np.testing.assert_allclose(p16, p32, atol=0.02)
    with torch.no_grad():
        v32 = policy.predict_values(torch.as_tensor(obs))
        v16 = fast.predict_values(torch.as_tensor(obs))
    np.testing.assert_allclose(v16.numpy(), v32.numpy(), atol=0.05)


def test_two_trainable_layers_path_matches_too(hf_model):
    backbone = Backbone.from_pretrained(trainable_layers=2, frozen_dtype="float32")
    from larl.model_files import load_tokenizer
    from larl.prompt import PromptTemplate

    tokenizer = load_tokenizer()
    template = PromptTemplate.from_tokenizer(tokenizer)
    backbone.set_prefix(torch.tensor(tokenizer.encode(template.prefix)))
    ids, last = tokenizer.batch([template.suffix(s) for s in STATES])
    features = backbone.top_forward(backbone.frozen_forward(ids), last)
    reference = reference_features(hf_model, tokenizer, [template.full(s) for s in STATES])
    torch.testing.assert_close(features, reference, rtol=0, atol=1e-3)


def test_checkpoint_round_trip_and_bad_checkpoints(env, policy, tmp_path):
    state = policy.trainable_state_dict()
    path = save_checkpoint(tmp_path / "ok.pt", trainable=state, optimizer=None, num_timesteps=5,
                           config={"args": {}, "policy_kwargs": {"model": None, "trainable_layers": 1,
                                                                 "dtype": "float32"}},
                           observation_dim=env.observation_space.shape[0])
    loaded = load_policy(path, env.observation_space, env.action_space)
    assert loaded._optimizer is None  # evaluation never builds an optimizer (it is built on first use)
    obs = observations(env)
    np.testing.assert_allclose(loaded.action_probabilities(obs), policy.action_probabilities(obs), atol=1e-6)

    (tmp_path / "corrupt.pt").write_bytes(b"\x00not a checkpoint" * 10)
    with pytest.raises(ValueError, match="not a readable larl checkpoint"):
        load_checkpoint(tmp_path / "corrupt.pt")
    torch.save({"format": "larl-checkpoint-v1", "path": Path("code")}, tmp_path / "objects.pt")  # not plain data
    with pytest.raises(ValueError, match="not a torch file of tensors and plain data"):
        load_checkpoint(tmp_path / "objects.pt")
    with pytest.raises(FileNotFoundError):
        load_checkpoint(tmp_path / "missing.pt")
    wrong_obs = save_checkpoint(tmp_path / "obs.pt", trainable=state, optimizer=None, num_timesteps=0,
                                config=load_checkpoint(path)["config"], observation_dim=99)
    with pytest.raises(ValueError, match="observations of size 99"):
        load_policy(wrong_obs, env.observation_space, env.action_space)
    two_layers = dict(state)
    two_layers["features_extractor.backbone.trainable.1.down"] = torch.zeros(1)
    with pytest.raises(ValueError, match="does not match"):
        policy.load_trainable_state_dict(two_layers)


def test_trained_policy_decides_the_same_in_bf16_as_in_fp32():
    from larl.evaluate import default_checkpoint

    env = LARLEnv("lane-4-density-2.0", simulator="sumo")  # real states, cheaply
    checkpoint = default_checkpoint("larl", ["lane-4-density-2.0"])
    try:
        obs, _ = env.reset(seed=3)
        states = [obs]
        for _ in range(11):
            obs, *_ = env.step(1)
            states.append(obs)
        fast = load_policy(checkpoint, env.observation_space, env.action_space)
        exact = load_policy(checkpoint, env.observation_space, env.action_space, dtype="float32")
    finally:
        env.close()
    batch = np.asarray(states, dtype=np.float32)
    p16, p32 = fast.action_probabilities(batch), exact.action_probabilities(batch)
    np.testing.assert_allclose(p16, p32, atol=0.05)  # the stated tolerance of the bf16 path (measured: ~0.03)
    clear = np.sort(p32, axis=1)[:, -1] - np.sort(p32, axis=1)[:, -2] > 0.1
    assert (p16.argmax(1) == p32.argmax(1))[clear].all()


def _episode_observations(n: int) -> np.ndarray:
    env = LARLEnv("lane-4-density-2.0", simulator="sumo")  # real consecutive states, cheaply
    try:
        obs, _ = env.reset(seed=3)
        states = [obs]
        for _ in range(n - 1):
            obs, *_ = env.step(1)
            states.append(obs)
    finally:
        env.close()
    return np.asarray(states, dtype=np.float32)


@pytest.mark.parametrize("dtype, tolerance", [("float32", 1e-4), ("bfloat16", 0.03)])
def test_reusing_shared_suffix_tokens_equals_computing_them_afresh(env, dtype, tolerance):
    """Consecutive decisions reuse the frozen layers' keys/values of the suffix tokens they share
    with the previous decision (singly and batched) and get the hidden states a fresh pass gives."""
    policy = make_policy(env, dtype=dtype)
    extractor, backbone = policy.features_extractor, policy.features_extractor.backbone
    observations = _episode_observations(8)
    reused = []
    for batch in ([0], [1], [2], [3, 4], [5, 1], [7, 0, 6]):  # samples of a batch reuse different lengths
        tokens = extractor.suffix_tokens(observations[batch])
        hidden = backbone.frozen_sequences(tokens)
        reused.append(backbone.reused_tokens)
        for sequence, ids in zip(hidden, tokens, strict=True):
            afresh = backbone.frozen_forward(torch.tensor([ids]))[0]
            error = (sequence.float() - afresh.float()).norm() / afresh.float().norm()
            assert error < tolerance, f"relative error {error:.2e} with {backbone.reused_tokens} reused tokens"
    assert reused[0] == 0 and max(reused[1:]) >= 10, reused  # "ego: lane i of n, v m/s\nsame lane: ..." repeats
    backbone.suffix_cache.clear()
    assert len(backbone.suffix_cache) == 0


def test_suffix_cache_keeps_the_most_recently_used_and_finds_the_longest_shared_prefix():
    from larl.policy.suffix_cache import CachedSuffix, SuffixCache

    entry = CachedSuffix(torch.zeros(1), torch.zeros(1), torch.zeros(1))
    cache = SuffixCache(capacity=2)
    cache.add((1, 2, 3), entry)
    cache.add((1, 2, 9, 9), entry)
    assert cache.longest_match((1, 2, 9, 4))[1] == 3 and cache.longest_match((5,)) == (None, 0)
    cache.longest_match((1, 2, 3))  # (1, 2, 3) is now the most recently used
    cache.add((7,), entry)
    assert len(cache) == 2 and cache.longest_match((1, 2, 9))[1] == 2  # (1, 2, 9, 9) was evicted
    with pytest.raises(ValueError, match="capacity"):
        SuffixCache(capacity=-1)


def test_trainable_layers_keep_the_prefix_keys_values_until_their_weights_change():
    backbone = Backbone(SHAPE, small_llama_weights(), trainable_layers=2, frozen_dtype="float32")
    backbone.set_prefix(torch.arange(3, 23))
    hidden, last = backbone.frozen_forward(torch.tensor([[5, 6, 7, 8], [9, 10, 11, 0]])), torch.tensor([3, 2])
    top, calls = backbone.trainable[-1], []
    key_values = top.key_values
    top.key_values = lambda *args: calls.append(args[0].shape[1]) or key_values(*args)
    prefix = backbone.prefix_len
    with torch.no_grad():
        before = backbone.top_forward(hidden, last)
        torch.testing.assert_close(backbone.top_forward(hidden, last), before, rtol=0, atol=0)
        assert calls.count(prefix) == 1  # the prefix went through the trainable layers once
        for weight in backbone.trainable.parameters():
            weight.mul_(1.1)  # as an optimizer step does, in place
        after = backbone.top_forward(hidden, last)
    assert calls.count(prefix) == 2
    recomputed = backbone.top_forward(hidden, last)  # with gradients: always from scratch
    assert recomputed.requires_grad and calls.count(prefix) == 3
    torch.testing.assert_close(after, recomputed.detach(), rtol=0, atol=1e-6)
    assert not torch.allclose(after, before)


def test_a_llama_config_with_what_the_decoder_does_not_compute_is_refused():
    config = {"model_type": "llama", "hidden_size": 576, "num_hidden_layers": 30, "num_attention_heads": 9,
              "num_key_value_heads": 3, "rms_norm_eps": 1e-5, "rope_theta": 1e5, "rope_scaling": None,
              "attention_bias": False, "mlp_bias": False, "hidden_act": "silu"}
    assert DecoderShape.from_config(config).head_dim == 64
    for key, value in (("rope_scaling", {"rope_type": "linear", "factor": 2.0}), ("attention_bias", True),
                       ("mlp_bias", True), ("hidden_act", "gelu")):
        with pytest.raises(ValueError, match=f"does not compute: {key}"):
            DecoderShape.from_config({**config, key: value})
    with pytest.raises(ValueError, match="Llama-architecture"):
        DecoderShape.from_config({**config, "model_type": "mistral"})


def test_legal_only_gives_the_actions_that_change_nothing_probability_zero_in_acting_and_in_ppo(env, policy):
    masked = make_policy(env, dtype="float32", legal_only=True)
    masked.load_trainable_state_dict(policy.trainable_state_dict())
    lane_0 = scene(vehicle(50.0, 0, vid=0), vehicle(70.0, 0, vx=20.0, vid=1))
    states = [STATES[0], STATES[1], lane_0]  # all legal; changing right (right continues it); left off the road
    obs = np.stack([encode(s, env.config.observation.max_vehicles) for s in states]).astype(np.float32)
    plain, probs = policy.action_probabilities(obs), masked.action_probabilities(obs)
    legal = np.array([[True, True, True], [True, True, False], [False, True, True]])
    assert (probs[~legal] == 0).all() and (plain > 0).all()
    np.testing.assert_allclose(probs, np.where(legal, plain, 0) / np.where(legal, plain, 0).sum(1, keepdims=True),
                               atol=1e-6)
    batch = torch.as_tensor(np.repeat(obs, 50, axis=0))
    actions, _, log_prob = masked(batch)
    assert legal[np.repeat(np.arange(3), 50), actions.numpy()].all()  # sampling never picks an illegal action
    _, evaluated, entropy = masked.evaluate_actions(batch, actions)
    torch.testing.assert_close(evaluated, log_prob)  # PPO's ratio sees the same masked distribution
    plain_entropy = policy.evaluate_actions(batch, actions)[2]
    assert torch.isfinite(entropy).all() and (entropy[50:] < plain_entropy[50:]).all()
    committed = make_policy(env, dtype="float32", legal_only=True, commit_changes=True)
    committed.load_trainable_state_dict(policy.trainable_state_dict())
    np.testing.assert_allclose(committed.action_probabilities(obs[1:2]), [[0.0, 1.0, 0.0]])  # no abort: keep only
    np.testing.assert_allclose(committed.action_probabilities(obs[[0, 2]]), probs[[0, 2]], atol=1e-6)
    with pytest.raises(ValueError, match="commit_changes masks the abort of a change: it needs legal_only"):
        make_policy(env, commit_changes=True)
