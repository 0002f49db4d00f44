"""Each LA-RL reward component against hand computation from the paper's formulas and Table I."""

from __future__ import annotations

import math

import numpy as np
import pytest

from larl.config import REWARDS, RewardConfig, get_scenario
from larl.reward import (
    REWARD_CLASSES,
    ExplorationTerm,
    FlowReward,
    LARLReward,
    RoomReward,
    Transition,
    lane_flow,
    lane_room,
    larl_components,
    larl_reward,
    n_env,
    simple_components,
    simple_reward,
)
from tests.conftest import scene, vehicle

CFG = RewardConfig()
R_ROI = 10.0


def components(prev, state, collision=False, n=10.0, exploration=0.0):
    return larl_components(prev, state, collision, exploration, CFG, n, R_ROI)


def test_speed_reward():
    lone = scene(vehicle(0.0, 1, vx=25.0, vid=0))
    assert components(lone, lone)["speed"] == pytest.approx((25 - 20) / 10)
    slow = scene(vehicle(0.0, 1, vx=12.0, vid=0))
    assert components(slow, slow)["speed"] == pytest.approx(-0.8)


def test_every_reward_name_has_a_class():
    assert set(REWARD_CLASSES) == set(REWARDS)


def exploration(reward, state) -> float:
    """R_exploration that ``reward``, reset, pays for a change starting at ``state``."""
    reward.reset()
    return reward(Transition(state, state, False, True, started_change=True))[0]["exploration"]


def exploration_sum(moves: list[tuple[float, bool, bool]]) -> float:
    """Σ R_exploration over (time [s], started a change, aborted a change) steps of one episode."""
    term = ExplorationTerm(CFG)
    return sum(term(t, started, aborted) for t, started, aborted in moves)


def test_exploration_paid_when_a_change_starts_and_negative_when_oscillating():
    assert exploration_sum([(0.2, True, False)]) == pytest.approx(CFG.r_exp)
    assert exploration_sum([(0.2, False, False)]) == 0.0
    spaced = [(0.0, True, False), (CFG.min_change_interval, True, False)]
    assert exploration_sum(spaced) == pytest.approx(2 * CFG.r_exp)
    too_soon = [(0.2, True, False), (0.2 + CFG.min_change_interval - 0.2, True, False)]
    assert exploration_sum(too_soon) == pytest.approx(0.0)  # +r_exp, then −r_exp
    assert exploration_sum([(0.2, True, False), (1.0, False, True)]) == pytest.approx(0.0)  # started, aborted
    assert exploration_sum([(0.2, True, True)]) == pytest.approx(0.0)  # the planner aborts at once
    term, flags = ExplorationTerm(CFG), []
    for t, started, aborted in too_soon + [(9.0, False, True)]:
        term(t, started, aborted)
        flags.append(term.too_soon)
    assert flags == [False, True, False]  # the second change is the one paid −r_exp


def test_asking_for_a_change_at_every_step_earns_no_more_than_changing_once():
    """A change takes ~2.5 s; requests while one is under way change nothing (no start)."""
    dt, change_steps = 0.2, 13
    every_step = [(dt * k, k % change_steps == 0, False) for k in range(1, 301)]
    once = [(dt * k, k == 1, False) for k in range(1, 301)]
    assert exploration_sum(every_step) <= exploration_sum(once) == pytest.approx(CFG.r_exp)
    assert exploration_sum(every_step) < 0


def test_exploration_in_the_reward_comes_from_the_changes_started():
    s = scene(vehicle(0.0, 1, vid=0), time=0.2)
    reward = LARLReward(CFG, get_scenario("lane-3-density-1.0"), R_ROI)
    requested = Transition(s, s, False, True)  # a request that started nothing
    assert reward(requested)[0]["exploration"] == 0.0
    assert reward(Transition(s, s, False, True, started_change=True))[0]["exploration"] == CFG.r_exp
    assert not reward.too_soon
    assert reward(Transition(s, s, False, True, started_change=True))[0]["exploration"] == -CFG.r_exp
    assert reward.too_soon  # at the same time as the previous change
    reward.reset()
    assert reward(Transition(s, s, False, True, started_change=True))[0]["exploration"] == CFG.r_exp


def test_room_reward_pays_only_a_change_toward_more_room():
    """Behind a car 5 m/s slower 30 m ahead: a change to the empty lane 0 earns +r_exp, one to lane 2, whose leader
    is 15 m ahead and as slow, earns −r_exp (LA-RL's reward pays both); too soon is still −r_exp."""
    ego, leader = vehicle(0.0, 1, vx=25.0, vid=0), vehicle(30.0, 1, vx=20.0, vid=1)
    close = vehicle(20.0, 2, vx=20.0, vid=2)
    toward_free = scene(ego, leader, close, target_lane=0, time=0.2)
    toward_close = scene(ego, leader, close, target_lane=2, time=0.2)
    assert lane_room(toward_free, 1, CFG) == pytest.approx(30.0 - 5.0 + CFG.room_horizon * -5.0)
    assert lane_room(toward_free, 0, CFG) == CFG.perception_range
    assert lane_room(toward_free, 1, CFG) > lane_room(toward_free, 2, CFG)
    scenario = get_scenario("lane-3-density-1.0")
    room, paper = RoomReward(CFG, scenario, R_ROI), LARLReward(CFG, scenario, R_ROI)
    assert exploration(room, toward_free) == exploration(paper, toward_free) == CFG.r_exp
    assert exploration(room, toward_close) == -CFG.r_exp and exploration(paper, toward_close) == CFG.r_exp
    assert room(Transition(toward_free, toward_free, False, True, started_change=True))[0]["exploration"] == -CFG.r_exp
    refused = scene(ego, leader, close, time=0.2)  # started and aborted in one step: the target lane is lane 1 again
    room.reset()
    assert room(Transition(refused, refused, False, True, started_change=True, aborted_change=True))[0][
        "exploration"] == -2 * CFG.r_exp


def test_flow_reward_pays_only_a_change_toward_more_room_into_traffic_no_slower():
    """Lane 0 has room (a leader 40 m ahead) but slow traffic (15 and 17 m/s within 100 m) against the ego lane's
    20 m/s: the flow reward charges the change the room reward pays; lane 2 has room and traffic at 25 m/s: paid; so
    is a change into traffic slower by no more than flow_margin; vehicles behind or beyond perception_range don't
    count."""
    ego, leader = vehicle(0.0, 1, vx=22.0, vid=0), vehicle(20.0, 1, vx=20.0, vid=1)
    slow = (vehicle(40.0, 0, vx=15.0, vid=2), vehicle(80.0, 0, vx=17.0, vid=3), vehicle(-10.0, 0, vx=30.0, vid=4))
    fast = (vehicle(25.0, 2, vx=25.0, vid=5), vehicle(150.0, 2, vx=5.0, vid=6))
    to_slow, to_fast = (scene(ego, leader, *slow, *fast, target_lane=lane, time=0.2) for lane in (0, 2))
    assert lane_flow(to_slow, 0, CFG) == pytest.approx(16.0) and lane_flow(to_slow, 2, CFG) == pytest.approx(25.0)
    assert lane_flow(scene(ego, target_lane=1), 1, CFG) == CFG.v_max  # a free lane
    assert lane_room(to_slow, 0, CFG) > lane_room(to_slow, 1, CFG)  # room now, slower flow
    scenario = get_scenario("lane-3-density-1.0")
    flow, room = FlowReward(CFG, scenario, R_ROI), RoomReward(CFG, scenario, R_ROI)
    assert exploration(flow, to_fast) == CFG.r_exp and exploration(flow, to_slow) == -CFG.r_exp
    assert exploration(room, to_slow) == CFG.r_exp
    within = scene(ego, leader, vehicle(40.0, 2, vx=19.5, vid=2), target_lane=2, time=0.2)  # 19.5 against 20 m/s
    assert exploration(flow, within) == CFG.r_exp
    closer = scene(ego, leader, vehicle(10.0, 2, vx=19.5, vid=2), target_lane=2, time=0.2)  # less room
    assert exploration(flow, closer) == -CFG.r_exp


def test_overtake_reward_uses_c_pos_and_c_neg():
    prev = scene(vehicle(100.0, 1, vid=0), vehicle(102.0, 0, vid=1), vehicle(90.0, 2, vid=2))
    ahead = scene(vehicle(104.0, 1, vid=0), vehicle(103.0, 0, vid=1), vehicle(91.0, 2, vid=2))
    behind = scene(vehicle(100.0, 1, vid=0), vehicle(103.0, 0, vid=1), vehicle(101.0, 2, vid=2))
    assert components(prev, ahead)["overtake"] == pytest.approx(5.0 * 1 / 10.0)
    assert components(prev, behind)["overtake"] == pytest.approx(-0.5 * 1 / 10.0)


def test_n_env_from_density():
    s = get_scenario("lane-3-density-1.0")
    gap = (12 + 22.5) / 1.0 * math.exp(-5 / 40 * 3)  # highway-env's spacing [m]
    assert n_env(s, CFG) == pytest.approx(200.0 / gap)
    assert n_env(get_scenario("lane-5-density-3.0"), CFG) > n_env(s, CFG)


def test_collision_reward():
    s = scene(vehicle(0.0, 1, vid=0))
    assert components(s, s, collision=True)["collision"] == -2.0
    assert components(s, s)["collision"] == 0.0


def test_longitudinal_ttc_and_distance_ego_lane():
    s = scene(vehicle(0.0, 1, vx=25.0, vid=0), vehicle(30.0, 1, vx=20.0, vid=1))
    c = components(s, s)
    assert c["lon_ttc"] == pytest.approx(-0.2 / 5.0)  # gap 25 m, closing 5 m/s
    assert c["distance"] == pytest.approx(-0.2 / 25.0 - 0.2 / 30.0)  # ego-lane gap, then d_min
    assert c["lat_ttc"] == 0.0


def test_target_lane_leader_counts_only_during_a_change():
    keep = scene(vehicle(0.0, 1, vx=25.0, vid=0), vehicle(20.0, 0, vx=25.0, vid=1))
    change = scene(vehicle(0.0, 1, vx=25.0, vid=0), vehicle(20.0, 0, vx=25.0, vid=1), target_lane=0)
    d_min = -0.2 / math.hypot(20.0, 4.0)
    assert components(keep, keep)["distance"] == pytest.approx(d_min)
    c = components(change, change)
    assert c["lon_ttc"] == 0.0  # same speed: not closing
    assert c["distance"] == pytest.approx(-0.2 / 15.0 + d_min)


def test_lateral_ttc_and_distance():
    s = scene(vehicle(0.0, 1, vid=0), vehicle(5.0, 2, vy=-1.0, vid=1))
    c = components(s, s)
    assert c["lat_ttc"] == pytest.approx(-0.2 / 2.0)  # lateral gap 2 m, closing 1 m/s
    assert c["distance"] == pytest.approx(-0.2 / 2.0 - 0.2 / math.hypot(5.0, 4.0))
    outside_roi = scene(vehicle(0.0, 1, vid=0), vehicle(15.0, 2, vy=-1.0, vid=1))
    assert components(outside_roi, outside_roi)["lat_ttc"] == 0.0


def test_total_is_scaled_into_unit_interval_and_zero_off_road():
    s = scene(vehicle(0.0, 1, vx=25.0, vid=0))
    c = components(s, s, exploration=CFG.r_exp)
    assert larl_reward(c, True, CFG) == pytest.approx((0.5 + 0.4) / 4.0)
    assert larl_reward(c, False, CFG) == 0.0
    crash = components(s, scene(vehicle(0.0, 1, vx=0.0, vid=0), vehicle(2.0, 1, vid=1)), True)
    assert larl_reward(crash, True, CFG) == -1.0


def test_simple_reward_equals_highway_envs_own(empty_env):
    from larl.state import Control

    hw = empty_env.sim.env.unwrapped
    for control in (Control(1.0, 0.01), Control(-2.0, -0.02), Control(0.0, 0.0)):
        result = empty_env.sim.step(control)
        ours = simple_reward(simple_components(result.state, result.collision, not result.offroad, CFG), CFG)
        assert ours == pytest.approx(hw._reward(np.zeros(2)), abs=1e-12)


def fixed_behaviour_results(actors: tuple) -> dict[str, dict[str, float]]:
    """Each fixed behaviour of larl.reward_ranking driven for 20 s from the ego at 25 m/s in lane 1."""
    from larl.env import LARLEnv
    from larl.reward_ranking import BEHAVIOURS, drive
    from larl.scene import Actor, Scene

    start = Scene("fixed-behaviours", 3, 20.0, Actor(1, 100.0, 25.0), actors)
    env = LARLEnv("lane-3-density-1.0", duration=20.0)
    results = {}
    for name, make in BEHAVIOURS.items():
        env.reset_scene(start)
        results[name] = drive(env, make(), env.state)
    env.close()
    assert all(r["success"] for r in results.values())
    return results


def test_the_reward_ranks_fixed_behaviours_as_a_driver_would():
    """Behind a car 10 m/s slower with free lanes beside: changing once beats staying behind it and
    beats weaving (a change request at every step), which gains the same speed at a cost; the rule
    decider's overtake beats staying too. On an empty road weaving earns the least."""
    from larl.scene import Actor

    slow = fixed_behaviour_results((Actor(1, 140.0, 15.0),))
    assert slow["keep"]["return"] < slow["change-once"]["return"]
    assert slow["change-every-step"]["return"] < slow["change-once"]["return"]
    assert slow["keep"]["return"] < slow["rule"]["return"] and slow["rule"]["changes started"] == 1
    assert slow["change-once"]["exploration"] == pytest.approx(CFG.r_exp)
    assert slow["change-every-step"]["exploration"] < 0 < slow["change-every-step"]["changes started"]
    empty = fixed_behaviour_results(())
    assert empty["change-every-step"]["return"] < min(empty["keep"]["return"], empty["change-once"]["return"])


def test_a_subset_of_behaviours_gets_its_own_ranking_file():
    from larl.reward_ranking import BEHAVIOURS, default_out

    assert default_out(list(BEHAVIOURS)).name == "reward_ranking.md"
    assert default_out(["keep", "rule"]).name == "reward_ranking_keep_rule.md"
    assert default_out(list(BEHAVIOURS), "larl-room").name == "reward_ranking_larl-room.md"


def test_a_ranking_writes_a_sum_that_rounds_to_zero_without_a_sign():
    import pandas as pd

    from larl.reward_ranking import rounded

    table = rounded(pd.DataFrame({"exploration": [-0.0001, -0.04, 0.0]}, index=["change-once", "rule", "keep"]))
    assert [f"{v}" for v in table["exploration"]] == ["0.0", "-0.04", "0.0"]
