"""A short real PPO run: it trains, checkpoints after each update, resumes, and logs."""

from __future__ import annotations

import pytest
import torch

from larl.checkpoint import load_checkpoint
from larl.policy.backbone import load_model
from larl.train import main, read_progress

TOP = "features_extractor.backbone.trainable.0.gate_up"


def test_ppo_run_checkpoints_resumes_and_changes_the_trainable_weights(tmp_path):
    out = tmp_path / "run"
    common = ["--n-steps", "64", "--n-epochs", "2"]
    main(["--scenario", "lane-3-density-1.0", "--vehicles-count", "8", "--timesteps", "192", "--out", str(out),
          *common])
    first = load_checkpoint(out / "checkpoints" / "last.pt")
    assert first["num_timesteps"] == 192
    top = load_model().model.layers[-1].mlp
    pretrained = torch.cat([top.gate_proj.weight, top.up_proj.weight])
    assert not torch.equal(first["trainable"][TOP], pretrained)  # θ_train moved
    assert set(first["optimizer"]["state"])  # Adam state is kept for resuming

    with pytest.raises(SystemExit, match="already holds a run"):
        main(["--timesteps", "256", "--out", str(out)])
    main(["--resume", "--timesteps", "256", "--out", str(out)])
    second = load_checkpoint(out / "checkpoints" / "last.pt")
    assert second["num_timesteps"] == 256 and not torch.equal(second["trainable"][TOP], first["trainable"][TOP])
    progress = read_progress(out)
    assert progress["time/total_timesteps"].tolist() == [64, 128, 192, 256]
    assert "train/policy_gradient_loss" in progress and (out / "training_curve.png").is_file()
    assert len(list(out.glob("events.out.tfevents.*"))) >= 1


def test_training_runs_on_sumo_with_parallel_processes(tmp_path):
    out = tmp_path / "sumo"
    main(["--sim", "sumo", "--scenario", "lane-4-density-2.0", "--vehicles-count", "10", "--timesteps", "64",
          "--n-steps", "32", "--n-epochs", "1", "--n-envs", "2", "--out", str(out)])  # one libsumo per process
    checkpoint = load_checkpoint(out / "checkpoints" / "last.pt")
    assert checkpoint["num_timesteps"] == 64 and checkpoint["config"]["args"]["sim"] == "sumo"
