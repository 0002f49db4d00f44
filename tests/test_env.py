from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import larl
from larl.config import ACTION_KEEP
from larl.env import LARLEnv
from larl.state import decode

INFO_KEYS = {"time", "x", "speed", "acceleration", "jerk", "lane", "ttc", "slack_lon", "slack_lat",
             "collision", "unsolvable", "rewards", "action", "illegal_action"}


def test_registered_id_and_gymnasium_checker():
    larl.register()  # idempotent
    env = gym.make(larl.ENV_ID, scenario="lane-4-density-2.0")
    assert env.unwrapped.config.scenario.lanes == 4
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_step_info_and_observation():
    env = LARLEnv("lane-4-density-2.0")
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs) and decode(obs).lanes == 4
    obs, reward, terminated, truncated, info = env.step(ACTION_KEEP)
    assert INFO_KEYS <= set(info) and -1.0 <= reward <= 1.0
    assert set(info["rewards"]) == {"speed", "exploration", "overtake", "collision", "lon_ttc", "lat_ttc", "distance"}
    assert set(env.last_timing) == {"planner", "simulator", "solve"}
    with pytest.raises(ValueError, match="invalid action"):
        env.step(7)
    env.close()


def test_same_seed_same_trajectory():
    def run() -> np.ndarray:
        env = LARLEnv("lane-5-density-3.0")
        env.reset(seed=11)
        xs = [env.step(a)[4]["x"] for a in [0, 1, 1, 2, 1, 1, 1, 0] * 3]
        env.close()
        return np.array(xs)

    np.testing.assert_array_equal(run(), run())


def test_simple_reward_selectable():
    env = LARLEnv("lane-3-density-1.0", reward="simple", vehicles_count=5)
    env.reset(seed=0)
    info = env.step(ACTION_KEEP)[4]
    assert set(info["rewards"]) == {"collision_reward", "right_lane_reward", "high_speed_reward", "on_road_reward"}
    env.close()


@pytest.mark.parametrize("kwargs,match", [({"simulator": "carla"}, "carla"), ({"reward": "fancy"}, "fancy"),
                                          ({"scenario": "lane-2-density-9.0"}, "lane-2-density-9.0"),
                                          ({"vehicles_density": -1.0}, "vehicles_density")])
def test_bad_configuration_is_a_clear_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LARLEnv(**kwargs)


@pytest.mark.parametrize("seed", [0, 1])
def test_lane_keep_drives_a_full_60_s_low_density_episode_safely(seed):
    """make bench runs the same check over 10 seeds."""
    env = LARLEnv("lane-3-density-1.0")
    env.reset(seed=seed)
    steps = unsolvable = 0
    while True:
        _, _, terminated, truncated, info = env.step(ACTION_KEEP)
        steps += 1
        unsolvable += info["unsolvable"]
        assert not info["collision"]
        if terminated or truncated:
            break
    assert steps == 300 and unsolvable == 0 and info["time"] == pytest.approx(60.0)
    env.close()
