from __future__ import annotations

import pytest

from larl.stats import wilson_interval


def test_wilson_interval_known_values_and_edges():
    low, high = wilson_interval(8, 10)
    assert low == pytest.approx(0.4902, abs=1e-4) and high == pytest.approx(0.9433, abs=1e-4)
    assert wilson_interval(0, 5)[0] == 0.0 and wilson_interval(5, 5)[1] == 1.0
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_mcnemar_exact_known_values():
    from larl.stats import mcnemar_exact

    a = [True] * 1 + [False] * 9 + [True] * 20  # 1 track only a succeeds on, 9 only b, 20 both
    b = [False] * 1 + [True] * 9 + [True] * 20
    only_a, only_b, p = mcnemar_exact(a, b)
    assert (only_a, only_b) == (1, 9) and p == pytest.approx(22 / 1024)  # R: binom.test(1, 10)$p.value
    assert mcnemar_exact([False] * 5, [True] * 5)[2] == pytest.approx(2 / 32)
    assert mcnemar_exact([True, False], [False, True])[2] == 1.0 and mcnemar_exact([True], [True])[2] == 1.0
    with pytest.raises(ValueError):
        mcnemar_exact([True], [True, False])


def test_paired_difference_interval_covers_the_shift_and_is_reproducible():
    import numpy as np

    from larl.stats import paired_difference

    rng = np.random.default_rng(1)
    b = rng.normal(1000.0, 50.0, size=100)
    a = b + 20.0 + rng.normal(0.0, 5.0, size=100)  # a drives ~20 m farther on every track
    mean, low, high = paired_difference(a, b)
    assert low < 20.0 < high and low > 15.0 and mean == pytest.approx(float(np.mean(a - b)))
    assert paired_difference(a, b) == (mean, low, high)
    with pytest.raises(ValueError):
        paired_difference([1.0], [2.0])


def test_report_compares_methods_pairwise_over_the_seeds_both_ran():
    import pandas as pd

    from larl.report import paired_table

    def method(name: str, indices: range, success: list[bool], progress: list[float]) -> pd.DataFrame:
        return pd.DataFrame({"sim": "highway", "method": name, "scenario": "lane-3-density-3.0",
                             "index": list(indices), "success": success, "progress": progress,
                             "standing_time": [12.0 if i == 5 else 0.0 for i in indices]})

    tracks = pd.concat([method("LA-RL", range(12), [True] * 12, [1100.0 + i for i in range(12)]),
                        method("Lane keep + MPC", range(10), [True] * 3 + [False] * 7, [1000.0] * 10)])
    (row,) = paired_table(tracks, "highway", ["lane-3-density-3.0"]).to_dict("records")
    assert row["Paired tracks"] == 10 and row["Only A / only B succeeded"] == "7 / 0"  # tracks 10, 11 unpaired
    assert row["McNemar p"] == f"{2 / 2 ** 7:.3g}" and row["Δ progress A − B [m] [95% CI]"].startswith("+104.5 [")
    assert row["Succeeded, stood ≥ 10 s, A / B"] == "1 / 0"  # track 5: both stood 12 s; only A succeeded there
    assert paired_table(tracks, "sumo", ["lane-3-density-3.0"]).empty
    assert len(paired_table(tracks, "highway", ["lane-3-density-3.0"], against={"Lane keep + MPC"})) == 1
    assert paired_table(tracks, "highway", ["lane-3-density-3.0"], against={"LA-RL"}).empty  # LA-RL is A


def method(name: str, traffic: str, progress: float, seed: int = 0, planner: str = "slack"):
    """Six successful tracks of ``name`` on lane-3-density-3.0 (highway-env), progress ``progress`` + index [m]."""
    import pandas as pd

    decider = {"Lane keep": "keep", "Rule (gap": "rule"}.get(name[:9], name)
    return pd.DataFrame({"sim": "highway", "method": name, "scenario": "lane-3-density-3.0", "index": range(6),
                         "traffic": traffic, "success": True, "progress": [progress + i for i in range(6)],
                         "standing_time": 0.0, "training_seed": seed, "decider": decider, "planner": planner,
                         "checkpoint_sha256": f"{name}{seed}"})


def test_under_a_traffic_variant_the_report_pairs_la_rl_with_lane_keep_and_the_rule_decider_of_that_traffic():
    import pandas as pd

    from larl.report import variant_paired_table

    tracks = pd.concat([method("LA-RL 1 Hz dwell", "cleared-crashes", 1100.0),
                        method("LA-RL 1 Hz dwell", "cleared-crashes", 1050.0, seed=1),  # same tracks, own row
                        method("Lane keep + MPC", "cleared-crashes", 1000.0),
                        method("DQN (MLP)", "cleared-crashes", 900.0),  # not a planner-only decider: no row
                        method("SO-DM System", "cleared-crashes", 900.0),  # a paper baseline: no row
                        method("Lane keep + MPC", "default", 500.0),  # another traffic: never paired with it
                        method("LA-RL 1 Hz dwell", "default", 600.0)])
    seed0, seed1 = variant_paired_table(tracks, ["lane-3-density-3.0"]).to_dict("records")
    assert (seed0["Simulator"], seed0["Traffic variant"], seed0["A"], seed0["B"], seed0["Training seed"]) == (
        "highway", "cleared-crashes", "LA-RL 1 Hz dwell", "Lane keep + MPC", 0)
    assert seed0["Paired tracks"] == 6 and seed0["Δ progress A − B [m] [95% CI]"] == "+100.0 [+100.0, +100.0]"
    assert seed1["Training seed"] == 1 and seed1["Δ progress A − B [m] [95% CI]"] == "+50.0 [+50.0, +50.0]"
    assert variant_paired_table(tracks[tracks["traffic"] == "default"], ["lane-3-density-3.0"]).empty


def test_the_report_pairs_every_training_seed_with_the_planner_only_deciders_on_its_planner():
    import pandas as pd

    from larl.report import seed_paired_table

    tracks = pd.concat([method("LA-RL 1 Hz pull", "default", 1100.0, planner="pull-out"),
                        method("LA-RL 1 Hz pull", "default", 1030.0, seed=2, planner="pull-out"),
                        method("LA-RL", "default", 1200.0),  # one training seed: in the simulators' tables only
                        method("Lane keep + MPC pull-out", "default", 1000.0, planner="pull-out"),
                        method("Lane keep + MPC", "default", 900.0)])  # another planner: not its baseline
    seed0, seed2 = seed_paired_table(tracks, ["lane-3-density-3.0"]).to_dict("records")
    assert (seed0["Simulator"], seed0["Scenario"], seed0["A"], seed0["B"], seed0["Training seed"]) == (
        "highway", "lane-3-density-3.0", "LA-RL 1 Hz pull", "Lane keep + MPC pull-out", 0)
    assert seed0["Δ progress A − B [m] [95% CI]"] == "+100.0 [+100.0, +100.0]"
    assert seed2["Training seed"] == 2 and seed2["Δ progress A − B [m] [95% CI]"] == "+30.0 [+30.0, +30.0]"
    assert seed_paired_table(tracks[tracks["training_seed"] == 0], ["lane-3-density-3.0"]).empty


def test_report_spreads_success_across_training_seeds():
    import pandas as pd

    from larl.report import seeds_table

    def run(seed: int, successes: int) -> pd.DataFrame:
        return pd.DataFrame({"sim": "highway", "method": "LA-RL", "scenario": "lane-3-density-1.0", "index": range(10),
                             "training_seed": seed, "success": [True] * successes + [False] * (10 - successes),
                             "progress": 1000.0 + 10 * seed, "lane_changes": seed * 2,
                             "reversed_changes": [1] * seed + [0] * (10 - seed), "keep_share": 1.0 - 0.1 * seed})

    (row,) = seeds_table(pd.concat([run(0, 10), run(1, 8), run(2, 6)])).to_dict("records")
    assert row["S.R. per seed [%]"] == "100.0 / 80.0 / 60.0" and row["S.R. mean ± sd [%]"] == "80.0 ± 20.0"
    assert row["Progress mean ± sd [m]"] == "1010 ± 10"
    assert row["L.C. per track per seed"] == "0.00 / 2.00 / 4.00"
    assert row["Reversed ≤ 5 s per seed [% of L.C.]"] == "– / 5 / 5"  # 1 of 20 and 2 of 40; none changed: no share
    assert row["Lane keep per seed [% of decisions]"] == "100 / 90 / 80"
    assert seeds_table(run(0, 10)).empty  # one seed: no spread


def test_the_report_pairs_each_method_with_the_planner_only_deciders_on_its_planner_and_with_itself():
    import pandas as pd

    from larl.report import readable_pairs

    runs = pd.DataFrame([("LA-RL", "larl", "slack", "c0"), ("LA-RL pull-out", "larl", "pull-out", "c0"),
                         ("LA-RL simple reward", "larl", "slack", "c1"), ("Lane keep + MPC", "keep", "slack", ""),
                         ("Lane keep + MPC pull-out", "keep", "pull-out", ""), ("Rule", "rule", "slack", ""),
                         ("SO-DM System", "so-dm", "hard", ""), ("DQN (MLP)", "dqn-mlp", "slack", "c2")],
                        columns=["method", "decider", "planner", "checkpoint_sha256"])
    pairs = readable_pairs(pd.concat([runs, runs]))  # a run's tracks: one row each
    assert frozenset(("LA-RL pull-out", "Lane keep + MPC pull-out")) in pairs
    assert frozenset(("LA-RL pull-out", "LA-RL")) in pairs  # one checkpoint on two planners
    assert frozenset(("LA-RL pull-out", "LA-RL simple reward")) not in pairs  # another checkpoint
    assert frozenset(("LA-RL pull-out", "Rule")) not in pairs  # the rule decider has no pull-out run
    assert frozenset(("SO-DM System", "Rule")) in pairs  # no planner-only run on "hard": the paper's planner
    assert frozenset(("DQN (MLP)", "SO-DM System")) not in pairs
    assert frozenset(("Lane keep + MPC", "Rule")) in pairs and len(pairs) == 12
