"""The registered deciders: each decides on real states of both simulators; the rule systems'
choices on hand-made scenes; the zero-shot language model against the plain Hugging Face forward."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from larl.baselines import BASELINES
from larl.checkpoint import load_checkpoint, save_checkpoint
from larl.config import ACTION_KEEP, ACTION_LEFT, ACTION_RIGHT, LONG_HORIZON_GAMMA, DRBFSMConfig
from larl.deciders import DECIDERS, check_decider_checkpoint, decider_info, make_decider
from larl.drb_fsm import DRBFSMDecider
from larl.env import LARLEnv, spaces
from larl.evaluate import default_checkpoint
from larl.protocols import get_protocol
from larl.so_dm import SODMDecider
from larl.state import encode
from larl.trainers import trainer, training_algorithms
from tests.conftest import scene, vehicle

# the language-model and trained deciders have their own tests (test_policy, test_baselines, below)
CHEAP = [name for name in DECIDERS if not (decider_info(name).llm or decider_info(name).checkpoint)]


@pytest.mark.parametrize("sim", ["highway", "sumo"])
def test_every_rule_decider_drives_real_states_in_both_simulators(sim):
    for name in CHEAP:
        env = LARLEnv("lane-3-density-2.0", simulator=sim, planner=decider_info(name).planner, duration=4.0)
        decider = make_decider(name, env.observation_space, env.action_space)
        obs, _ = env.reset(seed=1)
        for _ in range(20):
            (action,) = decider.decide(obs[None], ["episode"])
            assert action in (ACTION_LEFT, ACTION_KEEP, ACTION_RIGHT)
            obs, _, terminated, truncated, _ = env.step(int(action))
            if terminated or truncated:
                break
        env.close()


def test_so_dm_changes_to_the_faster_safe_lane_only():
    slow_ahead = scene(vehicle(0.0, 1, vx=25.0, vid=0), vehicle(30.0, 1, vx=15.0, vid=1))
    assert SODMDecider.action(slow_ahead) == ACTION_LEFT  # left first when both sides are free
    left_blocked = scene(vehicle(0.0, 1, vx=25.0, vid=0), vehicle(30.0, 1, vx=15.0, vid=1),
                         vehicle(-8.0, 0, vx=28.0, vid=2))  # a follower 3 m behind in the left lane
    assert SODMDecider.action(left_blocked) == ACTION_RIGHT
    free = scene(vehicle(0.0, 1, vx=25.0, vid=0), vehicle(150.0, 1, vx=15.0, vid=1))
    assert SODMDecider.action(free) == ACTION_KEEP  # nothing to gain within the horizon


def test_drb_fsm_prepares_waits_for_an_acceptable_gap_then_changes():
    config = DRBFSMConfig()
    decider = DRBFSMDecider(config)
    ego, slow = vehicle(0.0, 1, vx=25.0, vid=0), vehicle(30.0, 1, vx=15.0, vid=1)
    waiting = scene(ego, slow, vehicle(20.0, 0, vx=25.0, vid=2), vehicle(20.0, 2, vx=25.0, vid=3))  # no gap
    open_left = scene(ego, slow, vehicle(20.0, 2, vx=25.0, vid=3))

    def act(state) -> int:
        return int(decider.decide(encode(state, 16)[None], ["a"])[0])

    assert act(waiting) == ACTION_KEEP and decider.machines["a"].behaviour == "prepare"
    accept_steps = round(config.accept_time / 0.2)
    assert [act(open_left) for _ in range(accept_steps)] == [ACTION_KEEP] * (accept_steps - 1) + [ACTION_LEFT]
    assert decider.machines["a"].behaviour == "change" and decider.machines["a"].target == 0
    assert act(scene(ego, slow, target_lane=0)) == ACTION_KEEP  # lane keep continues the change
    assert int(decider.decide(encode(open_left, 16)[None], ["b"])[0]) == ACTION_KEEP  # another episode: its own
    with pytest.raises(ValueError, match="needs the episodes' keys"):
        decider.decide(encode(open_left, 16)[None])


def test_zero_shot_logits_are_the_language_models_next_token_logits():
    from larl.env import spaces
    from larl.policy.reference import load_model
    from larl.zero_shot import ZeroShotDecider

    env = LARLEnv("lane-3-density-1.0")
    obs, _ = env.reset(seed=2)
    decider = ZeroShotDecider(spaces()[0])
    ours = decider.logits(obs[None])[0]
    hf = load_model()
    extractor = decider.extractor
    ids = torch.tensor([extractor.tokenizer.encode(extractor.template.full(env.state))])
    with torch.no_grad():
        theirs = hf(input_ids=ids).logits[0, -1, [extractor.tokenizer.encode(str(a))[0] for a in range(3)]]
    assert torch.allclose(ours, theirs, atol=0.05 * theirs.abs().max())  # bf16 frozen layers
    assert int(decider.decide(obs[None], ["x"])[0]) == int(theirs.argmax())
    env.close()


def test_the_registry_names_what_each_decider_needs():
    assert decider_info("larl").checkpoint and decider_info("larl").llm
    assert decider_info("so-dm").planner == decider_info("drb-fsm").planner == "hard"
    shipped = [default_checkpoint("larl", [p.scenarios[0]]) for p in get_protocol("all")]
    assert len(set(shipped)) == 2 and all(path.is_file() for path in shipped)  # one per protocol, committed
    with pytest.raises(ValueError, match="unknown decider 'dilu'"):
        decider_info("dilu")
    # training takes its methods from the same registry: --algo names, the method each trains
    assert training_algorithms() == {"ppo-llm": "larl", **{name: name for name in BASELINES}}
    assert trainer("ppo-llm").reward == "larl" and trainer("dqn-cnn").reward == "simple"
    assert trainer("ppo-llm").observation_dim() == int(np.prod(spaces()[0].shape))
    with pytest.raises(ValueError, match="the keep decider is not trained"):
        check_decider_checkpoint("keep", shipped[0])
    assert np.array_equal(make_decider("keep", None, None).decide(np.zeros((3, 4))), [ACTION_KEEP] * 3)


def test_a_named_configuration_takes_only_checkpoints_trained_as_it_is_defined(tmp_path):
    shipped = default_checkpoint("larl", ["lane-3-density-1.0"])
    assert "gamma" not in load_checkpoint(shipped)["config"]["args"]  # predates the option: the paper's 0.8
    check_decider_checkpoint("larl", shipped)
    with pytest.raises(ValueError, match="with gamma = 0.8; the larl-plus decider is defined with gamma = 0.956"):
        check_decider_checkpoint("larl-plus", shipped)
    checkpoint = load_checkpoint(shipped)
    checkpoint["config"]["args"]["gamma"] = LONG_HORIZON_GAMMA
    plus = save_checkpoint(tmp_path / "plus.pt", **{k: checkpoint[k] for k in (
        "trainable", "optimizer", "num_timesteps", "config", "observation_dim")})
    check_decider_checkpoint("larl-plus", plus)
    with pytest.raises(ValueError, match="the larl decider is defined with gamma = 0.8"):
        check_decider_checkpoint("larl", plus)
    checkpoint["config"]["args"]["warm_start"] = "rule"  # LA-RL+'s γ after a warm start: not LA-RL+'s checkpoint
    warm = save_checkpoint(tmp_path / "warm.pt", **{k: checkpoint[k] for k in (
        "trainable", "optimizer", "num_timesteps", "config", "observation_dim")})
    with pytest.raises(ValueError, match="with warm_start = rule; the larl-plus decider is defined with warm_start = "):
        check_decider_checkpoint("larl-plus", warm)
    checkpoint["config"]["args"].update(warm_start="", prompt="informed", legal_only=True)
    legal = save_checkpoint(tmp_path / "legal.pt", **{k: checkpoint[k] for k in (
        "trainable", "optimizer", "num_timesteps", "config", "observation_dim")})
    check_decider_checkpoint("larl-legal", legal)
    with pytest.raises(ValueError, match="commit_changes = False; the larl-commit decider is defined with commit_chan"):
        check_decider_checkpoint("larl-commit", legal)
    with pytest.raises(ValueError, match="prompt = informed; the larl-plus decider is defined with prompt = paper"):
        check_decider_checkpoint("larl-plus", legal)
    with pytest.raises(ValueError, match="with prompt = paper; the larl-legal decider is defined with prompt = inf"):
        check_decider_checkpoint("larl-legal", plus)
