"""The SUMO backend against the real libsumo (one simulation per process: each test closes its own)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from larl.config import get_scenario
from larl.env import LARLEnv
from larl.geometry import bodies_overlap, corners
from larl.paths import SUMO_SCENARIOS
from larl.sims.placement import initial_traffic, vehicles_per_km_per_lane
from larl.sims.sumo import EGO_ID, SumoSimulator
from larl.sims.sumo_network import NetworkRequest, network_for
from larl.state import Control, VehicleState
from larl.vehicle_model import integrate

LIMITS = (-6.0, 3.0, 0.05)


@pytest.fixture
def sim():
    """A four-lane SUMO backend with one background vehicle, reset with seed 0."""
    simulator = SumoSimulator(get_scenario("lane-4-density-2.0", vehicles_count=1), LIMITS)
    simulator.reset(seed=0)
    yield simulator
    simulator.close()


def sumo_front(sim: SumoSimulator, vid: str) -> tuple[float, float]:
    return sim.traci.vehicle.getPosition(vid)


@pytest.mark.parametrize("lanes, density, seed", [(3, 1.0, 0), (4, 2.0, 5), (5, 3.0, 11)])
def test_placement_is_highway_envs_own(lanes, density, seed):
    from highway_env.envs.highway_env import HighwayEnv

    env = HighwayEnv(config={"lanes_count": lanes, "vehicles_count": 50, "vehicles_density": density})
    env.reset(seed=seed)
    expected = [(v.position[0], v.lane_index[2], v.speed) for v in env.unwrapped.road.vehicles]
    scenario = get_scenario("lane-3-density-1.0", lanes=lanes, vehicles_density=density)
    placed = [(v.x, v.lane, v.speed) for v in initial_traffic(scenario, seed)]
    np.testing.assert_allclose(placed, expected, rtol=0, atol=1e-9)


def test_density_mapping_matches_the_placed_traffic():
    scenario = get_scenario("lane-3-density-2.0", vehicles_count=400)
    xs = np.array([v.x for v in initial_traffic(scenario, 3)[1:]])
    measured = len(xs) / ((xs.max() - xs.min()) / 1000.0) / scenario.lanes
    assert measured == pytest.approx(vehicles_per_km_per_lane(scenario), rel=0.03)


def test_every_placed_vehicle_is_inserted_where_placed():
    scenario = get_scenario("lane-5-density-3.0")  # the densest setting
    simulator = SumoSimulator(scenario, LIMITS)
    try:
        state = simulator.reset(seed=2)
        placed = initial_traffic(scenario, 2)
        assert len(state.others) == scenario.vehicles_count == len(placed) - 1
        by_id = {v.id: v for v in state.others}
        for vid, vehicle in enumerate(placed[1:], start=1):
            assert by_id[vid].x == pytest.approx(vehicle.x, abs=1e-6)
            assert by_id[vid].lane == vehicle.lane and by_id[vid].y == pytest.approx(4.0 * vehicle.lane)
            assert by_id[vid].vx == pytest.approx(vehicle.speed)
        assert (state.ego.x, state.ego.lane, state.ego.vx) == pytest.approx((placed[0].x, placed[0].lane, 25.0))
    finally:
        simulator.close()


def test_a_known_sumo_pose_maps_to_larl_conventions(sim):
    # SUMO lane 0 is the rightmost; centre of larl lane 3 (rightmost of 4) is SUMO y = -6.
    ego = sim.state().ego
    vehicle = sim.traci.vehicle
    # front bumper 60 m ahead of the ego, 0.5 m right (south) of SUMO lane 1's centre, angle 95°
    # (navigational: 5° clockwise from east = pointing to the driver's right), 20 m/s
    vehicle.moveToXY("1", "", -1, ego.x + 60.0, -2.0 - 0.5, 95.0, keepRoute=2)
    vehicle.setSpeedMode("1", 0)
    vehicle.setSpeed("1", 20.0)
    sim.traci.simulationStep()  # one SUMO step applies the move
    front = sumo_front(sim, "1")
    other = next(v for v in sim.state().others if v.id == 1)
    heading = math.radians(5.0)
    assert vehicle.getLaneIndex("1") == 1 and other.lane == 2  # SUMO lane 1 of 4 = larl lane 2
    assert other.heading == pytest.approx(heading, abs=1e-6)
    assert other.x == pytest.approx(front[0] - 2.5 * math.cos(heading), abs=1e-6)
    assert other.y == pytest.approx(6.0 - front[1] - 2.5 * math.sin(heading), abs=1e-6)  # y_left = 6 m
    assert other.y == pytest.approx(8.5 - 2.5 * math.sin(heading), abs=0.2)  # 0.5 m right of lane 2's centre
    assert other.vx > 0 and other.vy > 0  # moving forward and to the right
    assert math.hypot(other.vx, other.vy) == pytest.approx(20.0, abs=1e-6)


def test_ego_follows_the_kinematic_model_to_a_centimetre(sim):
    start = sim.state().ego
    expected = np.array([start.x, start.y, start.vx, start.heading])
    controls = [(1.0, -0.03)] * 8 + [(0.0, 0.03)] * 8 + [(-2.0, 0.0)] * 4
    for a, delta in controls:
        state = sim.step(Control(a, delta)).state
        expected = integrate("bicycle-cog", expected, (a, delta), 0.2, sim.substeps, 5.0)
        ego = state.ego
        front = sumo_front(sim, EGO_ID)
        # where SUMO itself holds the ego (front bumper → centre, SUMO y → larl y)
        centre = (front[0] - 2.5 * math.cos(ego.heading), sim._y_left - front[1] - 2.5 * math.sin(ego.heading))
        assert np.hypot(centre[0] - expected[0], centre[1] - expected[1]) < 0.01
        assert (ego.x, ego.y, ego.heading) == pytest.approx((expected[0], expected[1], expected[3]), abs=1e-9)
        assert ego.speed == pytest.approx(expected[2], abs=1e-9)
        assert sim.traci.vehicle.getSpeed(EGO_ID) == pytest.approx(expected[2], abs=1e-6)
    assert state.ego.y < start.y - 0.5  # it did steer left (toward lower y)


def test_side_overlap_with_the_adjacent_lane_is_a_collision(sim):
    ego = sim.state().ego  # larl lane 3 (centre y = 12) = SUMO lane 0 (SUMO y = -6)
    sim._ego[1] -= 0.6  # the ego drifts 0.6 m left inside its own lane (still mapped to lane 3)
    vehicle = sim.traci.vehicle
    vehicle.setSpeedMode("1", 0)
    vehicle.setLaneChangeMode("1", 0)
    # alongside, in the adjacent lane (larl lane 2, SUMO lane 1, centre SUMO y = -2) 1.9 m right of its
    # centre: larl y = 9.9, its body reaches 10.9, the ego's from 12 - 0.6 - 1 = 10.4
    vehicle.moveToXY("1", "", -1, ego.x + 3.0, -2.0 - 1.9, 90.0, keepRoute=2)
    vehicle.setSpeed("1", ego.speed)
    result = sim.step(Control(0.0, 0.0))
    other = next(v for v in result.state.others if v.id == 1)
    assert (other.lane, result.state.ego.lane) == (2, 3) and bodies_overlap(result.state.ego, other)
    assert "1" not in sim.traci.simulation.getCollidingVehiclesIDList()  # SUMO alone misses it
    assert result.collision


def test_same_seed_same_trajectory_and_reload_between_episodes():
    scenario = get_scenario("lane-3-density-2.0", vehicles_count=20)
    simulator = SumoSimulator(scenario, LIMITS)
    try:
        runs = []
        for seed in (4, 9, 4):
            simulator.reset(seed=seed)
            runs.append([simulator.step(Control(0.5 * math.sin(k / 5), 0.01 * math.cos(k / 3))).state
                         for k in range(40)])
        assert runs[0] == runs[2]
        assert runs[0] != runs[1]
    finally:
        simulator.close()


def test_one_simulation_per_process_and_idempotent_close(sim):
    other = SumoSimulator(get_scenario("lane-3-density-1.0", vehicles_count=1), LIMITS)
    with pytest.raises(RuntimeError, match="one simulation per process"):
        other.reset(seed=0)
    sim.close()
    sim.close()
    try:
        assert other.reset(seed=0).lanes == 3  # free again once the holder closed
    finally:
        other.close()
    with pytest.raises(RuntimeError, match="reset"):
        other.step(Control(0.0, 0.0))


def test_bad_configuration_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="make sumo-networks"):
        network_for(NetworkRequest(7))  # a default network that is not committed
    with pytest.raises(ValueError, match="control limits"):
        SumoSimulator(get_scenario("lane-4-density-2.0"), (1.0, 3.0, 0.05))


def test_lane_keep_episode_through_the_env():
    env = LARLEnv("lane-4-density-2.0", simulator="sumo")  # 30 s
    try:
        env.reset(seed=0)
        start, steps, done = env.state.ego.x, 0, False
        while not done:
            _, reward, terminated, truncated, info = env.step(1)
            steps += 1
            done = terminated or truncated
            assert math.isfinite(reward) and not info["unsolvable"]
        assert steps == 150 and not info["collision"]
        assert env.state.time == pytest.approx(30.0)
        assert env.state.ego.x - start > 400.0
    finally:
        env.close()


def test_generator_rebuilds_the_committed_networks(tmp_path):
    subprocess.run([sys.executable, "-c", "import sys; sys.path.insert(0, 'sumo_scenarios'); import generate; "
                    f"from pathlib import Path; generate.main(Path({str(tmp_path)!r}))"],
                   check=True, cwd=Path(__file__).resolve().parents[1], capture_output=True)

    def body(path: Path) -> list[str]:
        text = path.read_text()
        return text[text.index("-->"):].splitlines()  # everything after netconvert's header comment

    assert body(tmp_path / "highway-4-lanes.net.xml") == body(SUMO_SCENARIOS / "highway-4-lanes.net.xml")


def test_overlap_test_agrees_with_highway_env():
    from highway_env import utils

    rng = np.random.default_rng(0)
    agree = 0
    for _ in range(400):
        a, b = (VehicleState(x=rng.uniform(-4, 4), y=rng.uniform(-3, 3), vx=0, vy=0, heading=rng.uniform(-0.6, 0.6),
                             lane=0) for _ in range(2))
        polygon = [np.vstack([c, c[:1]]) for c in (corners(a), corners(b))]
        expected = utils.are_polygons_intersecting(polygon[0], polygon[1], np.zeros(2), np.zeros(2))[0]
        assert bodies_overlap(a, b) == bool(expected)
        agree += expected
    assert 50 < agree < 350  # both outcomes were exercised
