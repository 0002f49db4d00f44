"""The evaluation harness on real simulators: resume after a kill, bad input, Ray, videos, the report."""

from __future__ import annotations

import gzip
import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from larl.checkpoint import load_checkpoint, save_checkpoint
from larl.evaluate import default_checkpoint, main, read_run
from larl.report import build

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ["--scenario", "lane-4-density-2.0", "--scenario", "lane-3-density-1.0"]
SHORT = [*SCENARIOS, "--tracks", "2", "--duration", "6"]  # 2 tracks x 2 scenarios, 30 steps each


def table(out: Path) -> list[str]:
    """The run's summary table without the wall-clock column (control efficiency)."""
    lines = (out / "summary.md").read_text().splitlines()[2:]
    return ["|".join(line.split("|")[:-2]) for line in lines]


def evaluate_cli(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "larl.evaluate", *args], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


@pytest.mark.parametrize("sim", ["sumo", "highway"])
def test_a_killed_run_resumes_to_the_same_table(tmp_path, sim):
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    main(["--sim", sim, "--decider", "rule", *SHORT, "--out", str(whole)])

    process = evaluate_cli("--sim", sim, "--decider", "rule", *SHORT, "--out", str(killed))
    deadline = time.time() + 300
    while not list(killed.glob("tracks/*/*.json.gz")) and time.time() < deadline and process.poll() is None:
        time.sleep(0.01)
    process.send_signal(signal.SIGKILL)
    process.wait()
    finished = len(list(killed.glob("tracks/*/*.json.gz")))
    assert 1 <= finished < 4, "the kill came after the first track and before the last"

    main(["--sim", sim, "--decider", "rule", *SHORT, "--out", str(killed)])
    assert table(killed) == table(whole)
    _, tracks = read_run(killed)
    assert sorted((t["scenario"], t["index"]) for t in tracks) == sorted(
        (s, i) for s in ("lane-4-density-2.0", "lane-3-density-1.0") for i in range(2))
    with gzip.open(next(killed.glob("tracks/lane-4-density-2.0/000.json.gz")), "rt") as f:
        stored = json.load(f)
    assert len(stored["steps"]["x"]) == stored["metrics"]["steps"] == 30  # the whole step log is kept


def test_bad_input_is_a_clear_error_and_overwrites_nothing(tmp_path, capsys):
    for bad in (["--decider", "dilu"], ["--protocol", "five-lane"], ["--tracks", "0"], ["--duration", "-1"],
                ["--decider", "keep", "--compile"], ["--threads", "-1"]):
        with pytest.raises(SystemExit):
            main([*bad, "--out", str(tmp_path / "x")])
    for bad, message in ((["--decider", "keep", "--scenario", "lane-7-density-1.0"], "unknown scenario 'lane-7"),
                         (["--decider", "larl", "--checkpoint", str(tmp_path / "none.pt")], "no checkpoint at"),
                         (["--decider", "larl", *SHORT], "the tracks belong to the protocols challenging"),
                         (["--decider", "keep", "--scenario", "lane-3-density-1.0", "--tracks", "101"],
                          "at most 100 tracks per scenario"),
                         (["--decider", "keep", "--scenario", "lane-3-density-1.0", "--video", "100"],
                          "--video 100: lane-3-density-1.0 has tracks 0-99")):
        capsys.readouterr()
        with pytest.raises(SystemExit) as exit_info:  # one argparse error line, exit status 2
            main([*bad, "--out", str(tmp_path / "x")])
        assert exit_info.value.code == 2 and f"error: {message}" in capsys.readouterr().err

    trained = load_checkpoint(default_checkpoint("larl", ["lane-3-density-1.0"]))
    save_checkpoint(tmp_path / "other.pt", trainable=trained["trainable"], optimizer=None,
                    num_timesteps=trained["num_timesteps"], config=trained["config"],
                    observation_dim=trained["observation_dim"] + 10)  # as if trained on another layout
    with pytest.raises(SystemExit):
        main(["--decider", "larl", "--checkpoint", str(tmp_path / "other.pt"), *SHORT, "--out", str(tmp_path / "y")])
    assert "observations of size" in capsys.readouterr().err and not (tmp_path / "y").exists()

    out = tmp_path / "run"
    main(["--sim", "sumo", "--decider", "keep", *SHORT, "--out", str(out)])
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    with pytest.raises(SystemExit, match="another configuration"):
        main(["--sim", "sumo", "--decider", "rule", *SHORT, "--out", str(out)])
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before


def test_committed_checkpoint_drives_a_challenging_episode(tmp_path):
    assert default_checkpoint("larl", ["lane-4-density-2.0"]).is_file(), "the protocols' checkpoints are committed"
    summary = main(["--decider", "larl", "--scenario", "lane-4-density-2.0", "--tracks", "1", "--duration", "12",
                    "--out", str(tmp_path / "larl")])  # 12 s of the 30-s track: LLM decisions are slow on AVX2 CPUs
    _, (track,) = read_run(tmp_path / "larl")
    assert track["metrics"]["steps"] == 60 or track["metrics"]["collision"]
    assert track["metrics"]["progress"] > 100.0 and summary["tracks"].tolist() == [1]


def test_ray_backend_gives_the_same_tracks(tmp_path):
    pytest.importorskip("ray")
    local, remote = tmp_path / "local", tmp_path / "ray"
    args = ["--sim", "sumo", "--decider", "rule", *SHORT]
    main([*args, "--out", str(local)])
    main([*args, "--backend", "ray", "--out", str(remote)])
    assert table(remote) == table(local)


def test_video_and_report(tmp_path):
    paths = main(["--sim", "sumo", "--decider", "rule", "--scenario", "lane-4-density-2.0", "--duration", "3",
                  "--video", "1", "--out", str(tmp_path / "video")])
    assert [p.suffix for p in paths] == [".gif", ".png"] and all(p.stat().st_size > 10_000 for p in paths)

    runs = tmp_path / "runs"
    for sim, n in (("sumo", "3"), ("highway", "2")):
        main(["--sim", sim, "--decider", "keep", "--scenario", "lane-3-density-1.0", "--tracks", n,
              "--duration", "4", "--out", str(runs / f"{sim}__keep")])
    lines = build(runs, tmp_path / "report", readme=None, shortened=True)
    report = tmp_path / "report"
    for name in ("cross_sim", "table2_sumo", "table2_highway", "table4_lane_change_sumo"):
        assert {p.suffix for p in report.glob(f"{name}.*")} == {".md", ".csv", ".tex"}
    assert (report / "fig_success_rate_highway.png").is_file() and (report / "fig_success_steps_sumo.png").is_file()
    assert any("Lane keep + MPC | 2 |" in line for line in lines)  # cross-simulator: the 2 tracks run in both
    assert any("quoted, not reproduced" in line for line in lines)
    comparison = (report / "paper_comparison.md").read_text()  # the paper's rows, ours where run, "–" elsewhere
    assert "| Lane keep" not in comparison and "| DQN (MLP) | Low | 67.0 |" in comparison
    assert "| LA-RL | L5-D3.0 | 80.0 | 1.39 | 8.28 | – | – | – | – | – | – | – |" in comparison
    with pytest.raises(SystemExit, match="no evaluation runs"):
        build(tmp_path / "empty", tmp_path / "r2", readme=None)
    shutil.copytree(runs / "sumo__keep", runs / "sumo__keep__again")  # the same tracks of one method twice
    with pytest.raises(ValueError, match="in two runs: sumo__keep and sumo__keep__again"):
        build(runs, tmp_path / "r3", readme=None, shortened=True)
    shutil.rmtree(runs / "sumo__keep__again")
    seed1 = runs / "sumo__keep__seed1"  # another training seed of the same method: its own rows, not the site's
    shutil.copytree(runs / "sumo__keep", seed1)
    config = json.loads((seed1 / "config.json").read_text())
    (seed1 / "config.json").write_text(json.dumps(config | {"checkpoint_seed": 1}))
    for path in seed1.glob("tracks/*/*.json.gz"):  # marked: the seed-1 copy's tracks name another env seed
        path.write_bytes(gzip.compress(json.dumps(json.loads(gzip.decompress(path.read_bytes())) | {"seed": 7})
                                       .encode()))
    build(runs, tmp_path / "r5", readme=None, shortened=True)
    catalogue = json.loads((tmp_path / "r5" / "site" / "data" / "catalogue.js").read_text()
                           .removeprefix("LARL.catalogue = ").removesuffix(";\n"))
    keys = [entry["key"] for entry in catalogue]
    assert len(keys) == len(set(keys)) and {e["seed"] for e in catalogue if e["sim"] == "sumo"} == {100000}
    shutil.rmtree(seed1)
    config_file = runs / "sumo__keep" / "config.json"
    config_file.write_text(config_file.read_text().replace('"metrics_version": 2', '"metrics_version": 1'))
    with pytest.raises(ValueError, match="another metrics version than 2.*: sumo__keep; re-run them or remove"):
        build(runs, tmp_path / "r4", readme=None, shortened=True)


def test_compiled_runs_never_share_a_directory_with_eager_ones():
    """Compiled kernels round differently from eager bf16, so ``--compile`` is part of the run's
    configuration (its own hash and directory); the eager configuration's hash is unchanged by it."""
    from larl.evaluate import RunSpec, default_out, run_config

    shipped = default_checkpoint("larl", ["lane-4-density-2.0"])
    checkpoint = load_checkpoint(shipped)
    eager = RunSpec(sim="highway", decider="larl", checkpoint=str(shipped), planner="slack", duration=None)
    compiled = RunSpec(**{**eager.__dict__, "compile": True})
    assert run_config(eager, checkpoint)["hash"] != run_config(compiled, checkpoint)["hash"]
    assert "compiled_backbone" not in run_config(eager, checkpoint)
    assert default_out(compiled, "challenging", None).name == "highway__larl__challenging__compiled"


def test_another_checkpoint_gets_its_own_run_directory():
    """Each protocol's shipped checkpoint is its runs' default: another protocol's, or any other file,
    is named in the directory."""
    from larl.evaluate import RunSpec, default_out

    spec = RunSpec(sim="sumo", decider="larl", checkpoint=str(default_checkpoint("larl", ["lane-4-density-2.0"])),
                   planner="slack", duration=None)
    assert default_out(spec, "challenging", None).name == "sumo__larl__challenging"
    assert default_out(spec, None, ["lane-5-density-3.0"]).name == "sumo__larl__lane-5-density-3.0"
    assert default_out(spec, "three-lane", None).name == "sumo__larl__three-lane__larl-challenging"
    assert default_out(spec, "all", None).name == "sumo__larl__all__larl-challenging"
    other = RunSpec(**{**spec.__dict__, "checkpoint": "eval/checkpoints/larl-simple-reward/checkpoints/last.pt"})
    assert default_out(other, "challenging", None).name == "sumo__larl__challenging__larl-simple-reward"
