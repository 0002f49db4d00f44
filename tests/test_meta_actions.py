"""The meta-action layer: the controller port equals highway-env's ControlledVehicle/MDPVehicle on
the same states, and meta-action episodes run in both simulators."""

from __future__ import annotations

import numpy as np
import pytest

from larl.env import LARLEnv
from larl.meta_actions import FASTER, IDLE, LANE_LEFT, LANE_RIGHT, SLOWER, MetaActionController, speed_index


def test_controller_port_equals_highway_envs_vehicle_controllers():
    from highway_env.vehicle.controller import MDPVehicle

    env = LARLEnv("lane-3-density-1.0", actions="meta", vehicles_count=1)
    env.reset(seed=0)
    road = env.sim.env.unwrapped.road
    ours = MetaActionController()
    for action in [IDLE, LANE_LEFT, IDLE, IDLE, FASTER, IDLE, LANE_RIGHT, SLOWER, IDLE, IDLE] * 2:
        state = env.state
        ego = state.ego
        theirs = MDPVehicle(road, np.array([ego.x, ego.y]), ego.heading, ego.speed,
                            target_lane_index=("0", "1", env.actions.target_lane),
                            target_speed=env.actions.controller.target_speed)
        theirs.speed_index = speed_index(theirs.target_speed, tuple(theirs.target_speeds))
        ours.target_lane, ours.target_speed = env.actions.target_lane, env.actions.controller.target_speed
        control = ours.act(action, state)
        label = {IDLE: None, LANE_LEFT: "LANE_LEFT", LANE_RIGHT: "LANE_RIGHT", FASTER: "FASTER", SLOWER: "SLOWER"}
        theirs.act(label[action])
        assert control.steering == pytest.approx(theirs.action["steering"], abs=1e-12)
        assert control.acceleration == pytest.approx(theirs.action["acceleration"], abs=1e-12)
        assert ours.target_lane == theirs.target_lane_index[2] and ours.target_speed == theirs.target_speed
        env.step(action)
    env.close()


@pytest.mark.parametrize("sim", ["highway", "sumo"])
def test_meta_action_episodes_change_lanes_and_speed_in_both_simulators(sim):
    env = LARLEnv("lane-3-density-1.0", simulator=sim, actions="meta", vehicles_count=0, duration=12.0)
    assert env.action_space.n == 5
    env.reset(seed=0)
    start_lane, infos = env.state.lane_of(env.state.ego.y), []
    for action in [LANE_LEFT if start_lane > 0 else LANE_RIGHT] + [IDLE] * 19 + [FASTER] + [IDLE] * 19:
        infos.append(env.step(action)[4])
    assert infos[0]["started_change"] and env.state.lane_of(env.state.ego.y) != start_lane
    assert not env.state.changing and env.state.ego.speed == pytest.approx(30.0, abs=1.0)
    assert not any(i["collision"] or i["unsolvable"] for i in infos)
    with pytest.raises(ValueError, match="expected 0 .lane left"):
        env.step(7)
    env.close()
