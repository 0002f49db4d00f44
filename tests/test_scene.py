"""Scripted scenes: validation, scripted motion, both adapters realising them, the safety suite's oracle."""

from __future__ import annotations

import pandas as pd
import pytest

from larl.config import PlannerConfig
from larl.deciders import KeepDecider
from larl.env import LARLEnv
from larl.safety_suite import CASE_DURATION, avoidable, build_case, cases, run_case, run_suite
from larl.scene import Actor, LaneChange, Scene, ScriptedMotion, SpeedChange


def test_scripted_motion_brakes_and_changes_lane_as_written():
    actor = Actor(1, 50.0, 20.0, events=(SpeedChange(1.0, 5.0, 0.0), LaneChange(0.5, 0, 2.0)))
    motion = ScriptedMotion(actor, 4.0, 10.0)
    x, y, vx, vy, _ = motion.at(0.5)
    assert (x, y, vx, vy) == pytest.approx((60.0, 4.0, 20.0, 0.0), abs=1e-6)
    assert motion.at(1.5)[1:4] == pytest.approx((2.0, 17.5, -2.0), abs=0.01)  # 1-ms speed grid
    x_stop = 50.0 + 20.0 + 20.0 ** 2 / (2 * 5.0)  # 1 s at 20 m/s, then 40 m of braking
    assert motion.at(9.0)[:4] == pytest.approx((x_stop, 0.0, 0.0, 0.0), abs=1e-3)


@pytest.mark.parametrize("make,match", [
    (lambda: Scene("s", 3, 10.0, Actor(1, 0.0, 20.0), (Actor(1, 3.0, 20.0),)), "overlap at t = 0"),
    (lambda: Scene("s", 3, 10.0, Actor(1, 0.0, 20.0), (Actor(3, 30.0, 20.0),)), "lane 3, off the 3-lane road"),
    (lambda: Scene("s", 3, 10.0, Actor(1, 0.0, 20.0), (Actor(1, 30.0, 20.0, events=(LaneChange(1, -1, 1.0),)),)),
     "lane -1"),
    (lambda: Actor(1, 0.0, 20.0, length=-5.0), "length must be a positive length"),
    (lambda: SpeedChange(1.0, -6.0, 0.0), "rate > 0"),
    (lambda: Actor(1, 0.0, 20.0, driver="idm"), "unknown driver model 'idm'"),
    (lambda: build_case("tailgating", ego_speed=20.0), "unknown case family 'tailgating'"),
    (lambda: cases(["cut-in", "swerve"]), "unknown case family 'swerve'"),
])
def test_bad_scenes_are_refused_before_anything_runs(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_the_oracle_on_cases_with_known_answers():
    cfg = PlannerConfig()  # a_min = -8 m/s²
    assert avoidable(build_case("stationary", ego_speed=30.0, distance=60.0), cfg)  # stops in 56.25 m
    assert not avoidable(build_case("stationary", ego_speed=30.0, distance=30.0), cfg)
    assert avoidable(build_case("lead-braking", ego_speed=30.0, headway=1.5, deceleration=9.5), cfg)
    # a stopped 18-m truck 40 m ahead of a 30-m/s ego: 56.25 m of braking needed
    assert not avoidable(build_case("long-vehicle", ego_speed=30.0, length=18.0, headway=0.0, distance=40.0), cfg)


@pytest.mark.parametrize("simulator", ["highway", "sumo"])
def test_both_simulators_realise_a_scene_and_lane_keep_stops_behind_a_braking_truck(simulator):
    case = build_case("long-vehicle", ego_speed=25.0, length=18.0, headway=1.0, distance=0.0)
    env = LARLEnv("lane-3-density-1.0", simulator=simulator, vehicles_count=0, duration=CASE_DURATION)
    try:
        _, _ = env.reset_scene(case.scene)
        (truck,) = env.state.others
        assert (truck.length, truck.width, truck.id) == (18.0, 2.5, 1)
        assert truck.x == pytest.approx(case.scene.actors[0].x, abs=0.3)
        result = run_case(env, KeepDecider(), case)
        assert not result["collision"] and result["unsolvable_steps"] == 0
        assert 0.0 < result["min_gap"] < 10.0  # stopped close behind its rear bumper
        assert env.state.others[0].vx == pytest.approx(0.0, abs=1e-6)
    finally:
        env.close()


def test_a_stopped_safety_suite_resumes_case_by_case_to_the_same_table(tmp_path):
    partial = tmp_path / "highway__keep.partial.jsonl"
    whole = run_suite("highway", "keep", ["stationary", "cut-out"], partial=partial)
    assert len(whole) == len(cases(["stationary", "cut-out"]))
    assert len(partial.read_text().splitlines()) == len(whole)  # one line per case, written as it ends
    lines = partial.read_text().splitlines()
    partial.write_text("\n".join(lines[:5]) + "\n")  # as if stopped after five cases
    resumed = run_suite("highway", "keep", ["stationary", "cut-out"], partial=partial)
    pd.testing.assert_frame_equal(resumed, whole, check_dtype=False)
    with pytest.raises(ValueError, match="holds another run"):
        run_suite("highway", "rule", ["stationary"], partial=partial)


def test_the_safety_suite_refuses_a_missing_checkpoint_before_driving(tmp_path, capsys):
    from larl.safety_suite import main

    with pytest.raises(SystemExit) as stop:
        main(["--decider", "larl", "--checkpoint", str(tmp_path / "missing.pt"), "--out", str(tmp_path / "x.csv")])
    assert stop.value.code == 2 and "no checkpoint at" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
