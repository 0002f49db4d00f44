"""A short real PPO run: it trains, checkpoints after each update, resumes, and logs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from larl.checkpoint import load_checkpoint
from larl.config import LONG_HORIZON_GAMMA, PPOConfig, RewardConfig, WarmStartConfig
from larl.env import spaces
from larl.paths import VARIANTS
from larl.policy.actor_critic import load_policy
from larl.policy.reference import load_model
from larl.reward import LARL_COMPONENTS
from larl.ship import ship
from larl.train import main, parse_args, read_progress, warm_start_lines
from larl.trainers import trainer
from larl.warm_start import demonstrations as load_demonstrations
from larl.warm_start import discounted_returns, warm_start

TOP = "features_extractor.backbone.trainable.0.gate_up"
FAST = ["--dtype", "float32"]  # the fastest eager frozen layers on CPUs without native bf16 (bench-policy)


def test_ppo_run_checkpoints_resumes_and_changes_the_trainable_weights(tmp_path, capsys):
    out = tmp_path / "run"
    common = ["--n-steps", "32", "--n-epochs", "2", *FAST]
    main(["--scenario", "lane-3-density-1.0,lane-3-density-2.0", "--vehicles-count", "8", "--duration", "4",
          "--timesteps", "96", "--out", str(out), *common])
    first = load_checkpoint(out / "checkpoints" / "last.pt")
    assert first["num_timesteps"] == 96
    top = load_model().model.layers[-1].mlp
    pretrained = torch.cat([top.gate_proj.weight, top.up_proj.weight])
    assert not torch.equal(first["trainable"][TOP], pretrained)  # θ_train moved
    assert set(first["optimizer"]["state"])  # Adam state is kept for resuming

    with pytest.raises(SystemExit, match="already holds a run"):
        main(["--timesteps", "128", "--out", str(out)])
    with pytest.raises(SystemExit):  # trained with the paper's γ: not LA-RL+'s run to continue
        parse_args(["--resume", "--method", "larl-plus", "--out", str(out)])
    assert "was trained with gamma = 0.8, not as --method larl-plus" in capsys.readouterr().err
    parse_args(["--resume", "--method", "larl", "--out", str(out)])
    main(["--resume", "--timesteps", "128", "--out", str(out)])
    second = load_checkpoint(out / "checkpoints" / "last.pt")
    assert second["num_timesteps"] == 128 and not torch.equal(second["trainable"][TOP], first["trainable"][TOP])
    progress = read_progress(out)
    assert progress["time/total_timesteps"].tolist() == [32, 64, 96, 128]
    assert "train/policy_gradient_loss" in progress and (out / "training_curve.png").is_file()
    # 20-step episodes: every update logs each reward component's sum per episode, and the summary its share
    assert {f"rewards/{name}" for name in LARL_COMPONENTS} <= set(progress)
    assert progress["rewards/speed"].notna().all()
    # and the lateral moves: at most the episode's steps, those too soon and the planner's among the others
    moves = progress[[f"lateral/{move}" for move in ("started", "too_soon", "aborted", "planner_aborted")]]
    assert moves.notna().all().all() and (moves["lateral/started"] <= 20).all()
    assert (moves["lateral/too_soon"] <= moves["lateral/started"]).all()
    assert (moves["lateral/planner_aborted"] <= moves["lateral/aborted"]).all()
    summary = (out / "summary.md").read_text()
    assert "| speed |" in summary and "**128** control steps" in summary
    assert f"{moves['lateral/started'].iloc[-1]:.1f} lane changes started" in summary
    capsys.readouterr()
    main(["--resume", "--timesteps", "128", "--out", str(out)])  # a finished run: nothing trains, nothing changes
    assert "has trained 128 of 128 steps: nothing left to train" in capsys.readouterr().out
    assert torch.equal(load_checkpoint(out / "checkpoints" / "last.pt")["trainable"][TOP], second["trainable"][TOP])
    assert len(read_progress(out)) == len(progress)

    shipped = ship(out, tmp_path / "shipped", seeds_note="Seeds 1 and 2: the same command with --seed 1 / 2.")
    assert shipped.stat().st_size < 0.5 * (out / "checkpoints" / "last.pt").stat().st_size
    assert load_checkpoint(shipped)["optimizer"] is None
    assert "Seeds 1 and 2" in (shipped.parents[1] / "summary.md").read_text()
    policy = load_policy(shipped, *spaces())
    assert torch.equal(policy.state_dict()[TOP], second["trainable"][TOP])
    with pytest.raises(FileExistsError, match="already holds a checkpoint"):
        ship(out, tmp_path / "shipped")
    assert len(list(out.glob("events.out.tfevents.*"))) >= 1


def test_training_runs_on_sumo_with_parallel_processes(tmp_path):
    out = tmp_path / "sumo"
    main(["--sim", "sumo", "--scenario", "lane-4-density-2.0", "--vehicles-count", "10", "--timesteps", "64",
          "--n-steps", "32", "--n-epochs", "1", "--n-envs", "2", *FAST, "--out", str(out)])  # one libsumo per process
    checkpoint = load_checkpoint(out / "checkpoints" / "last.pt")
    assert checkpoint["num_timesteps"] == 64 and checkpoint["config"]["args"]["sim"] == "sumo"


@pytest.mark.parametrize("argv,message", [
    (["--timesteps", "-10"], "--timesteps must be >= 1"),
    (["--scenario", "lane-9-density-1.0"], "unknown scenario 'lane-9-density-1.0'"),
    (["--scenario", "three-lane,three-lane"], "unknown scenario 'three-lane'"),
    (["--sim", "carla"], "unknown --sim 'carla'"),
    (["--vehicles-count", "-1"], "--vehicles-count must be >= 0"),
    (["--threads", "-1"], "--threads must be >= 0"),
    (["--variant", str(VARIANTS / "imperfect-drivers.toml")], "the highway simulator cannot express them"),
    (["--variant", "no-such-variant.toml"], "no traffic-variant file at no-such-variant.toml"),
    (["--algo", "dqn-mlp", "--compile"], "--compile does not apply to dqn-mlp"),
    (["--algo", "dqn-mlp", "--gamma", "0.9"], "--gamma does not apply to dqn-mlp"),
    (["--gamma", "0"], "--gamma must be in (0, 1], got 0.0"),
    (["--method", "larl-plus", "--gamma", "0.9"], "--gamma 0.9 contradicts --method larl-plus"),
    (["--method", "larl-plus", "--algo", "dqn-mlp"], "--method larl-plus trains with --algo ppo-llm"),
    (["--method", "keep"], "the keep decider is not trained"),
    (["--method", "dilu"], "unknown decider 'dilu'"),
    (["--warm-start", "larl"], "--warm-start takes a planner-only decider on lateral actions, not larl"),
    (["--warm-start", "dilu"], "--warm-start: unknown decider 'dilu'"),
    (["--algo", "dqn-mlp", "--warm-start", "rule"], "--warm-start does not apply to dqn-mlp"),
    (["--method", "larl-plus", "--warm-start", "rule"], "--warm-start rule contradicts --method larl-plus"),
    (["--method", "larl-plus", "--prompt", "informed"], "--prompt informed contradicts --method larl-plus"),
    (["--method", "larl-plus", "--legal-only"], "--legal-only True contradicts --method larl-plus"),
    (["--method", "larl-1hz-room", "--reward", "larl"], "--reward larl contradicts --method larl-1hz-room"),
    (["--method", "larl-1hz-flow-warm", "--warm-start", "keep"],
     "--warm-start keep contradicts --method larl-1hz-flow-warm"),
    (["--commit-changes"], "--commit-changes masks the abort of a change: it needs --legal-only"),
    (["--resume"], "--resume needs --out"),
    (["--resume", "--out", "no-such-run"], "no checkpoint at no-such-run/checkpoints/last.pt"),
])
def test_bad_arguments_are_one_error_line(argv, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        parse_args(argv)
    assert exit_info.value.code == 2 and message in capsys.readouterr().err


def test_a_named_method_sets_the_options_that_define_it():
    args = parse_args(["--method", "larl-plus", *FAST])
    assert (args.algo, args.gamma) == ("ppo-llm", LONG_HORIZON_GAMMA)
    assert parse_args(["--method", "larl-plus", "--gamma", str(LONG_HORIZON_GAMMA)]).gamma == LONG_HORIZON_GAMMA
    assert parse_args([]).gamma == PPOConfig.gamma  # the paper's by default
    legal = parse_args(["--method", "larl-legal", *FAST])
    assert (legal.gamma, legal.prompt, legal.legal_only) == (LONG_HORIZON_GAMMA, "informed", True)
    commit = parse_args(["--method", "larl-commit", *FAST])
    assert (commit.legal_only, commit.commit_changes, commit.prompt) == (True, True, "informed")
    room = parse_args(["--method", "larl-1hz-room", *FAST])
    assert (room.reward, room.planner, room.dwell) == ("larl-room", "pull-out", RewardConfig.min_change_interval)
    assert parse_args(["--method", "larl-1hz-flow", *FAST]).reward == "larl-flow"
    warm = parse_args(["--method", "larl-1hz-flow-warm", *FAST])
    assert (warm.warm_start, warm.reward, parse_args(["--method", "larl-1hz-flow", *FAST]).warm_start) == (
        "rule", "larl-flow", "")
    kwargs = trainer("ppo-llm").policy_kwargs
    assert kwargs(legal)["legal_only"] and not kwargs(args)["legal_only"]  # saved with the checkpoint
    args.vehicles_count, args.duration = 3, 2
    env = trainer(args.algo).env(args)
    assert trainer(args.algo).model(args, env).gamma == LONG_HORIZON_GAMMA  # what PPO discounts with
    env.close()


def test_a_protocol_name_trains_on_its_scenarios():
    from larl.scenario_mix import ScenarioMix, parse_scenarios

    assert parse_scenarios("three-lane") == ("lane-3-density-1.0", "lane-3-density-2.0", "lane-3-density-3.0")
    mix = ScenarioMix(parse_scenarios("challenging"), vehicles_count=3)
    drawn = {mix.reset(seed=seed)[1]["scenario"] for seed in range(12)}
    assert drawn == set(parse_scenarios("challenging"))  # all three drawn, lanes 4 and 5
    _, _, _, _, info = mix.step(1)
    assert info["scenario"] == mix.scenario and mix.env.config.scenario.name == mix.scenario
    mix.close()


def test_a_warm_start_imitates_the_demonstrator_and_fits_the_value_head(tmp_path):
    assert discounted_returns([1.0, 1.0, 1.0], 0.5).tolist() == [1.75, 1.5, 1.0]  # Σ γ^k r_{t+k}, no bootstrap
    args = parse_args(["--warm-start", "rule", "--gamma", str(LONG_HORIZON_GAMMA), "--scenario", "lane-3-density-1.0",
                       "--vehicles-count", "6", "--duration", "2", *FAST])
    env = trainer(args.algo).env(args)
    policy = trainer(args.algo).model(args, env).policy
    env.close()
    before = {name: t.clone() for name, t in policy.trainable_state_dict().items()}
    config = WarmStartConfig(episodes=10, keep_fraction=1.0, epochs=2)
    record = warm_start(policy, args, tmp_path, config)
    assert sum(record["decisions"].values()) == 10 * 10  # ten 2-s episodes of 0.2-s decisions
    assert record["decisions"]["lane keep"] > 0 and len(record["losses_per_epoch"]) == 2
    assert set(record["agreement_train"]) == {"left change", "lane keep", "right change"}
    assert "lane keep" in (tmp_path / "warm_start.json").read_text()
    demonstrations = np.load(tmp_path / "demonstrations.npz")
    assert len(demonstrations["actions"]) == 100 and set(demonstrations["actions"]) <= {0, 1, 2}  # kept for a resume
    marked = {name: demonstrations[name] for name in demonstrations.files}
    np.savez(tmp_path / "demonstrations.npz", **{**marked, "returns": np.full(100, 7.0)})
    path = tmp_path / "demonstrations.npz"
    assert (load_demonstrations(args, config, path).returns == 7.0).all()  # the same request: read, not driven
    refit = dataclasses.replace(config, epochs=5, learning_rate=1e-4, keep_fraction=0.5)
    assert (load_demonstrations(args, refit, path).returns == 7.0).all()  # the fit's own settings: the same file
    args.gamma = 0.5  # another discount: the file is not this request's, so it is driven again and replaced
    assert not (load_demonstrations(args, config, path).returns == 7.0).any()
    assert '"gamma": 0.5' in str(np.load(path)["request"])
    assert "imitated the rule decider on 10 episodes" in "\n".join(warm_start_lines(tmp_path))
    after = policy.trainable_state_dict()
    for head in ("action_net.weight", "value_net.weight", TOP):
        assert not torch.equal(after[head], before[head])  # θ_P, θ_V and θ_train all moved
    assert not policy.training and not policy.features_extractor._cache  # back in inference mode, cache empty
