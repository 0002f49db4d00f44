"""The cross-simulator runner on real highway-env and SUMO: paired tracks, a resumable store, tables."""

from __future__ import annotations

import json

import pytest

from larl.compare_sims import main
from larl.stats import wilson_interval


def test_cross_simulator_table_resumes_from_its_store(tmp_path, capsys):
    common = ["--deciders", "keep", "--protocol", "challenging", "--tracks", "1", "--workers", "1",
              "--store", str(tmp_path / "store"), "--results", str(tmp_path)]
    summary = main(["--sims", "highway", "sumo", *common])
    assert len(summary) == 6  # 3 scenarios x 2 simulators
    assert set(summary["sim"]) == {"highway", "sumo"} and (summary["tracks"] == 1).all()
    rows = [json.loads(line) for line in (tmp_path / "store" / "tracks.jsonl").read_text().splitlines()]
    assert {r["seed"] for r in rows} == {100000}  # the protocol's first seed, the same in both simulators
    table = (tmp_path / "eval_highway_sumo.md").read_text()
    assert table.count("| keep |") == 3 and "sumo − highway" in table

    summary_again = main(["--sims", "sumo", *common])  # answered from the store, nothing rerun
    assert "running 0" in capsys.readouterr().out
    assert summary_again["success_rate"].tolist() == summary[summary["sim"] == "sumo"]["success_rate"].tolist()
    assert (tmp_path / "eval_sumo.csv").is_file()

    with pytest.raises(SystemExit, match="another configuration"):
        main(["--sims", "sumo", "--planner", "hard", *common])
    with pytest.raises(SystemExit):
        main(["--sims", "sumo", *common, "--protocol", "five-lane"])


def test_wilson_interval():
    low, high = wilson_interval(8, 10)
    assert low == pytest.approx(0.4902, abs=1e-4) and high == pytest.approx(0.9433, abs=1e-4)
    assert wilson_interval(0, 5)[0] == 0.0 and wilson_interval(5, 5)[1] == 1.0
    with pytest.raises(ValueError):
        wilson_interval(3, 2)
