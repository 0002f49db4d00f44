from __future__ import annotations

import math

import pytest

from larl.config import PULL_OUT_PARAMETERS, SCENARIOS, PlannerConfig, get_planner_config, get_scenario


def test_paper_scenarios_exist_with_their_durations():
    expected = {"lane-3-density-1.0": 60, "lane-3-density-2.0": 60, "lane-3-density-3.0": 60,
                "lane-4-density-2.0": 30, "lane-5-density-2.5": 30, "lane-5-density-3.0": 30}
    assert {name: s.duration for name, s in SCENARIOS.items()} == expected
    s = get_scenario("lane-5-density-2.5")
    assert (s.lanes, s.vehicles_density, s.steps, s.dt) == (5, 2.5, 150, 0.2)


def test_unknown_scenario_names_the_value():
    with pytest.raises(ValueError, match="lane-9-density-1.0"):
        get_scenario("lane-9-density-1.0")


@pytest.mark.parametrize("field,value", [("lanes", 0), ("vehicles_density", -1.0), ("duration", 0.0),
                                         ("vehicles_density", math.nan), ("lanes", 2.5)])
def test_bad_scenario_values_are_rejected(field, value):
    with pytest.raises(ValueError, match=field):
        get_scenario("lane-3-density-1.0", **{field: value})


def test_planner_variants_and_slack_weights():
    assert PlannerConfig().slack_weights == ((10.0, 500.0), (1000.0, 1000.0))
    quad, lin = PlannerConfig(variant="less-slack").slack_weights
    assert quad == pytest.approx((1.0, 50.0)) and lin == pytest.approx((100.0, 100.0))
    with pytest.raises(ValueError, match="softest"):
        PlannerConfig(variant="softest")


def test_a_planner_variant_records_only_the_parameters_it_reads():
    """An evaluation's configuration holds the planner's record: a pull-out parameter changes the pull-out
    variant's runs, never the slack planner's (whose runs stay resumable when one is added)."""
    slack, pull_out = PlannerConfig().record(), get_planner_config("pull-out").record()
    assert set(pull_out) - set(slack) == set(PULL_OUT_PARAMETERS)
    assert PlannerConfig(queue_gap=3.0, yaw_retry_margin=0.0).record() == slack
    assert get_planner_config("pull-out", queue_gap=3.0).record() != pull_out
