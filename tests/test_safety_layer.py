"""The safety layer: signed physics, braking authority, body-sized barriers, aborted lane changes."""

from __future__ import annotations

import numpy as np
import pytest

from larl.config import ACTION_KEEP, ACTION_LEFT, ACTION_RIGHT, PlannerConfig, get_scenario
from larl.deciders import RuleDecider
from larl.planner.mpc_dcbf import MPCDCBFPlanner
from larl.planner.reference import ReferenceTracker
from larl.sims import make_simulator
from larl.state import Control, VehicleState
from tests.conftest import place, scene, vehicle

CFG = PlannerConfig()
LIMITS = (CFG.a_min, CFG.a_max, CFG.steer_max)


def test_speed_is_signed_and_lanes_are_occupied_by_bodies():
    backwards = VehicleState(x=0.0, y=4.0, vx=-3.0, vy=0.0, heading=0.0, lane=1)
    assert backwards.speed == pytest.approx(-3.0) and vehicle(0.0, 1, vx=3.0).speed == pytest.approx(3.0)
    s = scene(vehicle(0.0, 1, vid=0), vehicle(10.0, 1, vid=1), vehicle(20.0, 0, dy=1.5, vid=2),
              vehicle(30.0, 2, vy=-1.5, vid=3))
    assert list(s.lanes_occupied(s.others[0])) == [1]
    assert list(s.lanes_occupied(s.others[1])) == [0, 1]  # edge at y = 2.5: straddles the boundary
    assert list(s.lanes_occupied(s.others[2])) == [2] and list(s.lanes_occupied(s.others[2], 1.0)) == [1, 2]
    assert s.leader(0).id == 2 and s.leader(1).id == 1
    assert s.leader(0, occupancy=True).id == 2 and s.follower(2, occupancy=True) is None


@pytest.mark.parametrize("simulator", ["highway", "sumo"])
def test_braking_at_standstill_holds_the_ego_at_zero(simulator):
    sim = make_simulator(simulator, get_scenario("lane-3-density-1.0", vehicles_count=1), LIMITS)
    try:
        state = sim.reset(seed=0)
        for _ in range(30):  # 6 s of full braking from 25 m/s: stopped after ~3.1 s, then held
            result = sim.step(Control(CFG.a_min, 0.0))
            assert result.state.ego.speed >= 0.0 and result.state.ego.x >= state.ego.x - 1e-9
            state = result.state
        assert state.ego.speed == 0.0
    finally:
        sim.close()


@pytest.mark.parametrize("stock", [False, True])
def test_highway_env_background_vehicles_do_not_roll_back_unless_stock(stock):
    """A stopped IDM car too close to its stopped leader brakes: stock highway-env reverses it."""
    from highway_env.vehicle.behavior import IDMVehicle

    from larl.sims.highway import HighwaySimulator

    sim = HighwaySimulator(get_scenario("lane-3-density-1.0", vehicles_count=1), LIMITS, stock_reversing=stock)
    try:
        sim.reset(seed=0)
        road = sim.env.unwrapped.road
        ego = sim.env.unwrapped.vehicle
        ego.position, ego.speed = np.array([0.0, 0.0]), 0.0
        follower = IDMVehicle(road, np.array([100.0, 4.0]), 0.0, 0.0)
        stopped = IDMVehicle(road, np.array([106.0, 4.0]), 0.0, 0.0, target_speed=0.0)
        road.vehicles = [ego, follower, stopped]
        start = follower.position[0]
        speeds = []
        for _ in range(10):
            sim.step(Control(0.0, 0.0))
            speeds.append(min(v.speed for v in sim.state().others))
        if stock:
            assert min(speeds) < -0.5 and follower.position[0] < start - 0.5
        else:
            assert min(speeds) == 0.0 and follower.position[0] == pytest.approx(start)
    finally:
        sim.close()


def test_full_braking_within_one_control_step_from_a_zero_previous_command():
    """A stopped car 6 m ahead of the 25-m/s ego right after a reset (previous command 0)."""
    planner = MPCDCBFPlanner(CFG)
    s = scene(vehicle(0.0, 1, vx=25.0, vid=0), vehicle(11.0, 1, vx=0.0, vid=1))
    tracker = ReferenceTracker(CFG)
    tracker.reset(s)
    plan = planner.plan(s, tracker.update(ACTION_KEEP, s))
    assert plan.diagnostics.solved and plan.control.acceleration == pytest.approx(CFG.a_min, abs=1e-6)
    assert CFG.a_min <= -8.0 and CFG.jerk_max * CFG.dt >= CFG.a_max - CFG.a_min


def _steady_gap(leader_length: float) -> float:
    """Bumper gap [m] at which the ego settles behind a stopped vehicle of ``leader_length``."""
    planner = MPCDCBFPlanner(CFG)
    ego = vehicle(0.0, 1, vx=10.0, vid=0)
    leader = VehicleState(x=60.0, y=4.0, vx=0.0, vy=0.0, heading=0.0, lane=1, length=leader_length, width=2.5,
                          id=1)
    tracker = ReferenceTracker(CFG)
    for k in range(100):
        s = scene(ego, leader, time=0.2 * k)
        if k == 0:
            tracker.reset(s)
        plan = planner.plan(s, tracker.update(ACTION_KEEP, s))
        speed = max(ego.vx + plan.control.acceleration * 0.2, 0.0)
        ego = VehicleState(x=ego.x + 0.5 * (ego.vx + speed) * 0.2, y=ego.y, vx=speed, vy=0.0, heading=0.0, lane=1,
                           id=0)
    assert ego.vx < 0.05
    return leader.x - ego.x - (leader_length + ego.length) / 2


@pytest.mark.parametrize("length", [5.0, 15.0])
def test_the_longitudinal_barrier_keeps_a_bumper_gap_behind_any_length(length):
    gap = _steady_gap(length)
    assert CFG.r_lon - 0.1 <= gap <= CFG.r_lon + 1.5  # stops at r_lon bumper to bumper, not overlapping


def test_the_lateral_barrier_counts_both_widths_and_lateral_motion():
    from larl.planner.mpc_dcbf import lateral_distance

    ego = vehicle(0.0, 1, vid=0)
    truck = VehicleState(x=0.0, y=8.0, vx=25.0, vy=-1.0, heading=0.0, lane=2, length=15.0, width=2.6, id=1)
    assert lateral_distance(ego, truck, CFG) == pytest.approx(1.0 + 1.3 + CFG.r_lat + 1.0 * CFG.dt)


def test_opposite_action_aborts_a_change_and_lane_keep_continues_it():
    tracker = ReferenceTracker(CFG)
    start = scene(vehicle(0.0, 1, vid=0))
    tracker.reset(start)
    ref = tracker.update(ACTION_LEFT, start)
    assert ref.started_change and (ref.origin_lane, ref.target_lane) == (1, 0)
    halfway = scene(vehicle(10.0, 1, dy=-1.5, vid=0), target_lane=0)
    assert halfway.changing
    assert tracker.update(ACTION_KEEP, halfway).target_lane == 0  # lane keep continues
    assert tracker.update(ACTION_LEFT, halfway).target_lane == 0  # so does the same direction
    aborted = tracker.update(ACTION_RIGHT, halfway)
    assert aborted.aborted_change and (aborted.origin_lane, aborted.target_lane) == (0, 1)
    done = scene(vehicle(20.0, 1, dy=-0.1, vid=0), target_lane=1)
    assert not done.changing and not tracker.update(ACTION_KEEP, done).changing


def test_the_planner_aborts_a_change_into_a_blocked_lane_instead_of_stopping(empty_env):
    """Changing left toward a lane whose car ahead is stopped 12 m away, own lane free."""
    place(empty_env, ego=(100.0, 1, 20.0), others=[(117.0, 0, 0.0)])
    _, _, _, _, info = empty_env.step(ACTION_LEFT)
    assert info["started_change"] or info["planner_aborted"]
    aborted = info["planner_aborted"]
    for _ in range(25):
        _, _, terminated, _, info = empty_env.step(ACTION_KEEP)
        aborted = aborted or info["planner_aborted"]
        assert not terminated
    ego = empty_env.state.ego
    assert aborted and abs(ego.y - 4.0) < 0.3 and ego.speed > 15.0  # back in its lane, still driving


def test_rule_decider_sees_a_car_straddling_into_the_target_lane():
    """The ego's leader is slow; a car from the left lane cuts in: its centre has just left the
    left lane, its body has not, so the left lane is not free."""
    ego, slow = vehicle(0.0, 1, vx=25.0, vid=0), vehicle(20.0, 1, vx=15.0, vid=1)
    assert RuleDecider.action(scene(ego, slow)) == ACTION_LEFT
    cutting = VehicleState(x=15.0, y=2.3, vx=20.0, vy=1.0, heading=0.05, lane=1, id=2)
    s = scene(ego, slow, cutting)
    assert s.leader(0) is None and 0 in s.lanes_occupied(cutting)  # by centre the left lane looks free
    assert RuleDecider.action(s) == ACTION_RIGHT


@pytest.mark.parametrize("simulator,unsurvivable,survivable", [("highway", 11, 0), ("sumo", 0, 1)])
def test_spawn_oracle_on_known_seeds(simulator, unsurvivable, survivable):
    """Tracks of lane-3-density-3.0 (eval/protocols.json): the ego spawned close behind a car that
    brakes harder than full braking can follow, and one that it can."""
    from larl.oracle import spawn_survivable
    from larl.protocols import all_seeds

    seeds = all_seeds()
    sim = make_simulator(simulator, get_scenario("lane-3-density-3.0"), LIMITS)
    try:
        assert not spawn_survivable(sim, seeds[unsurvivable], CFG)
        assert spawn_survivable(sim, seeds[survivable], CFG)
    finally:
        sim.close()
