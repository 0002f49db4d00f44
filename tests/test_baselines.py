"""The RL baselines: trained through larl.train on meta-actions and the contract's observations,
shipped small, evaluated in both simulators; another method's checkpoint is a clear error."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from larl.baselines import BASELINES, BaselineDecider, ObservationBuilder, build_policy
from larl.checkpoint import load_checkpoint, save_checkpoint
from larl.config import SLOW_DECISION_PERIOD
from larl.env import LARLEnv, spaces
from larl.evaluate import default_checkpoint
from larl.evaluate import main as evaluate
from larl.train import main as train

ONE_HZ = {"decision_period": SLOW_DECISION_PERIOD}  # the baselines' (highway-env's policy frequency)
SMOKE = ["--scenario", "lane-3-density-1.0,lane-4-density-2.0", "--vehicles-count", "5", "--duration", "4"]


@pytest.mark.parametrize("algo", ["dqn-mlp", "ppo-mlp", "ppo-attention"])
def test_a_baseline_trains_checkpoints_resumes_and_drives_both_simulators(algo, tmp_path):
    out = tmp_path / algo
    train(["--algo", algo, *SMOKE, "--timesteps", "256", "--out", str(out)])
    checkpoint = load_checkpoint(out / "checkpoints" / "last.pt")
    assert checkpoint["config"]["method"] == algo and checkpoint["config"]["args"]["reward"] == "simple"
    assert checkpoint["config"]["args"]["decision_period"] == SLOW_DECISION_PERIOD  # highway-env's 1 Hz
    assert checkpoint["config"]["args"]["decision_reward"] == "last"  # rewarded once per decision, as highway-env
    assert checkpoint["num_timesteps"] == 256
    del checkpoint["config"]["args"]["decision_reward"]  # as a run from before the option saved it
    save_checkpoint(out / "checkpoints" / "last.pt", **{key: value for key, value in checkpoint.items()
                                                        if key != "format"})
    train(["--resume", "--timesteps", "384", "--out", str(out)])
    resumed = load_checkpoint(out / "checkpoints" / "last.pt")
    # it resumes with the rewards it was trained on: then, each decision's control steps summed
    assert resumed["num_timesteps"] == 384 and resumed["config"]["args"]["decision_reward"] == "sum"
    for sim in ("highway", "sumo"):
        summary = evaluate(["--sim", sim, "--decider", algo, "--checkpoint", str(out / "checkpoints" / "last.pt"),
                            "--scenario", "lane-3-density-1.0", "--tracks", "2", "--duration", "3",
                            "--out", str(tmp_path / f"eval-{sim}")])
        assert int(summary["tracks"].sum()) == 2


def test_another_methods_checkpoint_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit):
        evaluate(["--decider", "dqn-mlp", "--checkpoint", str(default_checkpoint("larl", ["lane-3-density-1.0"])),
                  "--scenario", "lane-3-density-1.0",
                  "--tracks", "1", "--out", str(tmp_path / "x")])
    assert "is a checkpoint of ppo-llm, not of the dqn-mlp decider" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        train(["--algo", "sac-mlp"])
    assert "unknown --algo 'sac-mlp'" in capsys.readouterr().err


def test_the_cnn_baseline_decides_from_stacked_rasters_per_episode(tmp_path):
    space = ObservationBuilder("grayscale").space()
    policy = build_policy("dqn-cnn", space)
    path = save_checkpoint(tmp_path / "cnn.pt", trainable=policy.state_dict(), optimizer=None, num_timesteps=0,
                           config={"args": ONE_HZ, "method": "dqn-cnn"}, observation_dim=int(np.prod(space.shape)))
    env = LARLEnv("lane-3-density-1.0", actions="meta")
    decider = BaselineDecider(path, env.observation_space, env.action_space)
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        (action,) = decider.decide(obs[None], ["track-0"])
        obs = env.step(int(action))[0]
    frames = decider.builders["track-0"].raster.frames
    assert frames.shape == (4, 128, 64) and frames[-3:].any() and not frames[0].any()  # three frames so far
    with pytest.raises(ValueError, match="meta-action layer"):
        BaselineDecider(path, *spaces())
    other = save_checkpoint(tmp_path / "other.pt", trainable=policy.state_dict(), optimizer=None, num_timesteps=0,
                            config={"args": ONE_HZ, "method": "dqn-cnn"}, observation_dim=25)
    with pytest.raises(ValueError, match="observations of size 25"):
        BaselineDecider(other, env.observation_space, env.action_space)
    every_step = save_checkpoint(tmp_path / "5hz.pt", trainable=policy.state_dict(), optimizer=None, num_timesteps=0,
                                 config={"args": {}, "method": "dqn-cnn"}, observation_dim=int(np.prod(space.shape)))
    with pytest.raises(ValueError, match="trained deciding every 1 control steps; dqn-cnn decides every 5"):
        BaselineDecider(every_step, env.observation_space, env.action_space)
    env.close()
    assert set(BASELINES) == {"dqn-mlp", "dqn-cnn", "ppo-mlp", "ppo-attention"}
    assert torch.is_tensor(policy.state_dict()["q_net.features_extractor.cnn.0.weight"])  # NatureCNN on the raster


def test_ego_attention_ignores_absent_vehicles_and_attends_over_present_ones():
    import gymnasium as gym

    from larl.ego_attention import EgoAttentionExtractor

    torch.manual_seed(0)
    extractor = EgoAttentionExtractor(gym.spaces.Box(-1, 1, shape=(10, 7)))
    obs = torch.rand(2, 10, 7)
    obs[:, :, 0] = 0.0
    obs[:, :4, 0] = 1.0  # the ego and three vehicles present
    features, weights = extractor.attention(obs)
    assert features.shape == (2, 64) and torch.allclose(weights.sum(-1), torch.ones(2, 2))
    assert torch.all(weights[:, :, 4:] < 1e-6)  # no weight on absent rows
    changed = obs.clone()
    changed[:, 5:, 1:] = torch.rand(2, 5, 6)  # what absent rows hold does not matter
    assert torch.allclose(extractor(changed), features, atol=1e-6)
