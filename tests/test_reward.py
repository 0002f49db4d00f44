"""Each LA-RL reward component against hand computation from the paper's formulas and Table I."""

from __future__ import annotations

import math

import numpy as np
import pytest

from larl.config import ACTION_KEEP, ACTION_LEFT, ACTION_RIGHT, RewardConfig, get_scenario
from larl.reward import larl_components, larl_reward, n_env, simple_components, simple_reward
from tests.conftest import scene, vehicle

CFG = RewardConfig()
R_ROI = 10.0


def components(prev, action, state, collision=False, n=10.0):
    return larl_components(prev, action, state, collision, CFG, n, R_ROI)


def test_speed_reward():
    lone = scene(vehicle(0.0, 1, vx=25.0, vid=0))
    assert components(lone, ACTION_KEEP, lone)["speed"] == pytest.approx((25 - 20) / 10)
    slow = scene(vehicle(0.0, 1, vx=12.0, vid=0))
    assert components(slow, ACTION_KEEP, slow)["speed"] == pytest.approx(-0.8)


@pytest.mark.parametrize("lane,action,expected", [(1, ACTION_LEFT, 0.4), (1, ACTION_RIGHT, 0.4),
                                                  (0, ACTION_LEFT, 0.0), (2, ACTION_RIGHT, 0.0),
                                                  (1, ACTION_KEEP, 0.0)])
def test_exploration_reward_only_for_legal_changes(lane, action, expected):
    s = scene(vehicle(0.0, lane, vid=0))
    assert components(s, action, s)["exploration"] == pytest.approx(expected)


def test_overtake_reward_uses_c_pos_and_c_neg():
    prev = scene(vehicle(100.0, 1, vid=0), vehicle(102.0, 0, vid=1), vehicle(90.0, 2, vid=2))
    ahead = scene(vehicle(104.0, 1, vid=0), vehicle(103.0, 0, vid=1), vehicle(91.0, 2, vid=2))
    behind = scene(vehicle(100.0, 1, vid=0), vehicle(103.0, 0, vid=1), vehicle(101.0, 2, vid=2))
    assert components(prev, ACTION_KEEP, ahead)["overtake"] == pytest.approx(5.0 * 1 / 10.0)
    assert components(prev, ACTION_KEEP, behind)["overtake"] == pytest.approx(-0.5 * 1 / 10.0)


def test_n_env_from_density():
    s = get_scenario("lane-3-density-1.0")
    gap = (12 + 22.5) / 1.0 * math.exp(-5 / 40 * 3)  # highway-env's spacing [m]
    assert n_env(s, CFG) == pytest.approx(200.0 / gap)
    assert n_env(get_scenario("lane-5-density-3.0"), CFG) > n_env(s, CFG)


def test_collision_reward():
    s = scene(vehicle(0.0, 1, vid=0))
    assert components(s, ACTION_KEEP, s, collision=True)["collision"] == -2.0
    assert components(s, ACTION_KEEP, s)["collision"] == 0.0


def test_longitudinal_ttc_and_distance_ego_lane():
    s = scene(vehicle(0.0, 1, vx=25.0, vid=0), vehicle(30.0, 1, vx=20.0, vid=1))
    c = components(s, ACTION_KEEP, s)
    assert c["lon_ttc"] == pytest.approx(-0.2 / 5.0)  # gap 25 m, closing 5 m/s
    assert c["distance"] == pytest.approx(-0.2 / 25.0 - 0.2 / 30.0)  # ego-lane gap, then d_min
    assert c["lat_ttc"] == 0.0


def test_target_lane_leader_counts_only_during_a_change():
    keep = scene(vehicle(0.0, 1, vx=25.0, vid=0), vehicle(20.0, 0, vx=25.0, vid=1))
    change = scene(vehicle(0.0, 1, vx=25.0, vid=0), vehicle(20.0, 0, vx=25.0, vid=1), target_lane=0)
    d_min = -0.2 / math.hypot(20.0, 4.0)
    assert components(keep, ACTION_KEEP, keep)["distance"] == pytest.approx(d_min)
    c = components(change, ACTION_LEFT, change)
    assert c["lon_ttc"] == 0.0  # same speed: not closing
    assert c["distance"] == pytest.approx(-0.2 / 15.0 + d_min)


def test_lateral_ttc_and_distance():
    s = scene(vehicle(0.0, 1, vid=0), vehicle(5.0, 2, vy=-1.0, vid=1))
    c = components(s, ACTION_KEEP, s)
    assert c["lat_ttc"] == pytest.approx(-0.2 / 2.0)  # lateral gap 2 m, closing 1 m/s
    assert c["distance"] == pytest.approx(-0.2 / 2.0 - 0.2 / math.hypot(5.0, 4.0))
    outside_roi = scene(vehicle(0.0, 1, vid=0), vehicle(15.0, 2, vy=-1.0, vid=1))
    assert components(outside_roi, ACTION_KEEP, outside_roi)["lat_ttc"] == 0.0


def test_total_is_scaled_into_unit_interval_and_zero_off_road():
    s = scene(vehicle(0.0, 1, vx=25.0, vid=0))
    c = components(s, ACTION_LEFT, s)
    assert larl_reward(c, True, CFG) == pytest.approx((0.5 + 0.4) / 4.0)
    assert larl_reward(c, False, CFG) == 0.0
    crash = components(s, ACTION_KEEP, scene(vehicle(0.0, 1, vx=0.0, vid=0), vehicle(2.0, 1, vid=1)), True)
    assert larl_reward(crash, True, CFG) == -1.0


def test_simple_reward_equals_highway_envs_own(empty_env):
    from larl.state import Control

    hw = empty_env.sim.env.unwrapped
    for control in (Control(1.0, 0.01), Control(-2.0, -0.02), Control(0.0, 0.0)):
        result = empty_env.sim.step(control)
        ours = simple_reward(simple_components(result.state, result.collision, not result.offroad, CFG), CFG)
        assert ours == pytest.approx(hw._reward(np.zeros(2)), abs=1e-12)
