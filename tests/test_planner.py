"""MPC-DCBF planner: safety behind a braking leader, lane changes, variants, fallback."""

from __future__ import annotations

import numpy as np
import pytest

from larl.config import ACTION_KEEP, ACTION_LEFT, ACTION_RIGHT, PLANNER_VARIANTS, PlannerConfig, get_planner_config
from larl.env import LARLEnv
from larl.planner.mpc_dcbf import MPCDCBFPlanner, build_qp
from larl.planner.reference import ReferenceTracker
from larl.scene import Actor, Scene
from tests.conftest import place, scene, vehicle


def test_ego_never_hits_a_leader_braking_hard_and_slack_is_zero_while_feasible(empty_env):
    """Leader at 30 m brakes at 8 m/s² (harder than the ego's 6 m/s²) from 25 m/s to a stop."""
    (leader,) = place(empty_env, ego=(100.0, 1, 25.0), others=[(130.0, 1, 25.0)])
    hard = MPCDCBFPlanner(get_planner_config("hard"))
    feasible_steps, slack_when_feasible, min_gap = 0, 0.0, np.inf
    for _ in range(60):
        leader.act({"acceleration": max(-8.0, -leader.speed / 0.2), "steering": 0.0})
        hard.u_prev = empty_env.actions.planner.u_prev.copy()  # same problem as the slack planner's
        hard_feasible = hard.plan(empty_env.state, empty_env.actions.tracker.update(ACTION_KEEP, empty_env.state)
                                  ).diagnostics.solved
        _, _, terminated, _, info = empty_env.step(ACTION_KEEP)
        assert not info["collision"] and not terminated
        assert not info["unsolvable"]
        if hard_feasible:
            feasible_steps += 1
            slack_when_feasible = max(slack_when_feasible, info["slack_lon"], info["slack_lat"])
        min_gap = min(min_gap, info["leader_gap"])
    assert feasible_steps >= 30  # the check below is about most of the run
    assert slack_when_feasible < 1e-6
    assert leader.speed == 0.0 and empty_env.state.ego.speed < 0.1 and min_gap > 1.0


@pytest.mark.parametrize("action,start_lane,end_lane", [(ACTION_LEFT, 1, 0), (ACTION_RIGHT, 1, 2)])
def test_lane_change_to_a_free_lane_completes_within_5_s_centred(empty_env, action, start_lane, end_lane):
    place(empty_env, ego=(100.0, start_lane, 25.0), others=[(400.0, start_lane, 25.0)])
    _, _, _, _, info = empty_env.step(action)
    assert info["started_change"] and info["target_lane"] == end_lane
    steps = 1
    while steps < 25:  # 25 steps = 5 s
        _, _, _, _, info = empty_env.step(ACTION_KEEP)
        steps += 1
        ego = empty_env.state.ego
        if abs(ego.y - 4.0 * end_lane) < 0.1 and abs(ego.heading) < 0.01:
            break
    ego = empty_env.state.ego
    assert abs(ego.y - 4.0 * end_lane) < 0.1 and abs(ego.heading) < 0.01, f"not centred after {steps} steps"
    assert not info["unsolvable"] and info["slack_lat"] == 0.0


def test_hard_variant_reports_unsolvable_on_a_crowded_start():
    planner = MPCDCBFPlanner(get_planner_config("hard"))
    crowded = scene(vehicle(0.0, 1, vx=25.0, vid=0), vehicle(8.0, 1, vx=15.0, vid=1))
    tracker = ReferenceTracker(planner.config)
    tracker.reset(crowded)
    plan = planner.plan(crowded, tracker.update(ACTION_KEEP, crowded))
    assert not plan.diagnostics.solved and plan.diagnostics.status.startswith("fallback")
    assert plan.control.acceleration == planner.config.fallback_accel  # brake in lane
    # the slack variant solves the same state by relaxing the longitudinal barrier
    soft = MPCDCBFPlanner(get_planner_config("slack")).plan(crowded, tracker.update(ACTION_KEEP, crowded))
    cfg = planner.config
    assert soft.diagnostics.solved and soft.diagnostics.slack_lon > 0
    assert soft.control.acceleration == pytest.approx(cfg.a_min)  # full braking at the first step after a reset


def test_lateral_barrier_holds_the_ego_beside_a_vehicle_in_the_target_lane():
    planner = MPCDCBFPlanner(PlannerConfig())
    alongside = scene(vehicle(0.0, 1, vid=0), vehicle(1.0, 0, vid=1))
    tracker = ReferenceTracker(planner.config)
    tracker.reset(alongside)
    plan = planner.plan(alongside, tracker.update(ACTION_LEFT, alongside))
    ys = plan.diagnostics.trajectory[:, 1]
    assert plan.diagnostics.n_lateral == 1
    assert ys.min() >= 2.5 - 1e-6  # never closer than r_lat to the vehicle at y = 0


def test_barrier_signs_are_fixed_outside_the_solver():
    """No |·| reaches CasADi: the QP's constraints are affine in the decision variables."""
    import casadi as ca

    qp = build_qp(PlannerConfig())
    assert ca.depends_on(ca.jacobian(qp.g, qp.z), qp.z) is False
    assert ca.is_quadratic(qp.f, qp.z)


def test_reference_target_lane_persists_and_illegal_changes_are_flagged():
    cfg = PlannerConfig()
    tracker = ReferenceTracker(cfg)
    start = scene(vehicle(0.0, 0, vid=0))
    tracker.reset(start)
    illegal = tracker.update(ACTION_LEFT, start)
    assert illegal.illegal and illegal.target_lane == 0 and not illegal.started_change
    first = tracker.update(ACTION_RIGHT, start)
    assert first.started_change and first.target_lane == 1
    midway = scene(vehicle(10.0, 0, vid=0, dy=2.5), lanes=3)
    assert tracker.update(ACTION_KEEP, midway).target_lane == 1  # still changing
    assert tracker.update(ACTION_RIGHT, midway).target_lane == 1  # no second change mid-way
    arrived = scene(vehicle(20.0, 1, vid=0, dy=0.1), lanes=3)
    assert tracker.update(ACTION_KEEP, arrived).target_lane == 1
    assert tracker.update(ACTION_RIGHT, arrived).target_lane == 2


def test_variants_build_and_solve_every_name():
    state = scene(vehicle(0.0, 1, vid=0), vehicle(60.0, 1, vx=20.0, vid=1))
    for variant in PLANNER_VARIANTS:
        planner = MPCDCBFPlanner(get_planner_config(variant))
        tracker = ReferenceTracker(planner.config)
        tracker.reset(state)
        assert planner.plan(state, tracker.update(ACTION_KEEP, state)).diagnostics.solved
    with pytest.raises(ValueError):
        LARLEnv("lane-3-density-1.0", planner="no-such-variant")


def _queue_then_change(sim: str, variant: str) -> tuple[float, list[float]]:
    """Ego at 15 m/s, a vehicle stopped 60 m ahead in its lane (the middle one), the right lane free: 8 s of
    lane keep, then a right change asked every step for 5 s. (Bumper gap [m] when the change is asked, the
    ego's lateral positions [m] during it.)"""
    env = LARLEnv("lane-3-density-1.0", simulator=sim, planner=variant)
    env.reset_scene(Scene("queue", 3, 15.0, Actor(1, 100.0, 15.0), (Actor(1, 165.0, 0.0),)))
    for _ in range(40):
        _, _, terminated, _, info = env.step(ACTION_KEEP)
        assert not terminated
    gap, ys = info["leader_gap"], []
    for _ in range(25):
        _, _, terminated, _, info = env.step(ACTION_RIGHT)
        assert not terminated and not info["collision"]
        ys.append(env.state.ego.y)
    env.close()
    return gap, ys


@pytest.mark.parametrize("sim", ["highway", "sumo"])
def test_pull_out_variant_steers_round_a_stopped_vehicle_the_slack_planner_stays_behind(sim):
    """The fixed steering and yaw bounds hold the ego behind a stopped vehicle; the pull-out variant stops
    queue_gap behind it and reaches the next lane's centre (y = 8 m) within 5 s of the request."""
    cfg = get_planner_config("pull-out")
    gap, ys = _queue_then_change(sim, "pull-out")
    assert gap >= cfg.queue_gap - 0.1
    assert abs(ys[-1] - 8.0) < cfg.lane_reached_tol
    gap, ys = _queue_then_change(sim, "slack")
    assert gap < cfg.queue_gap - 1.0 and max(ys) < 6.0


def test_pull_out_variant_is_the_slack_planner_at_speed():
    """From 20 m/s up the pull-out variant's bounds are the fixed ones and its queue barrier is inactive."""
    state = scene(vehicle(0.0, 1, vx=25.0, vid=0), vehicle(40.0, 1, vx=20.0, vid=1), vehicle(-20.0, 2, vx=25.0, vid=2))
    controls = []
    for variant in ("slack", "pull-out"):
        planner = MPCDCBFPlanner(get_planner_config(variant))
        tracker = ReferenceTracker(planner.config)
        tracker.reset(state)
        plans = [planner.plan(state, tracker.update(action, state)) for action in (ACTION_KEEP, ACTION_RIGHT)]
        controls.append([(p.control.acceleration, p.control.steering) for p in plans])
    assert np.allclose(controls[0], controls[1], atol=1e-6)


def test_pull_out_variant_releases_only_the_leaders_the_ego_leaves_behind():
    """During a change the origin lane's leader is released at the steps the plan has the ego beside it;
    the target lane's leader is held throughout (as by the slack planner)."""
    planner = MPCDCBFPlanner(get_planner_config("pull-out"))
    origin, target = vehicle(10.0, 1, vx=0.0, vid=1), vehicle(15.0, 2, vx=10.0, vid=2)
    state = scene(vehicle(0.0, 1, vx=2.0, vid=0), origin, target)
    tracker = ReferenceTracker(planner.config)
    tracker.reset(state)
    ref = tracker.update(ACTION_RIGHT, state)
    n = planner.config.horizon
    x_bar = np.zeros((n, 4))
    x_bar[:, 1] = np.linspace(4.0, 8.0, n)  # a plan that takes the ego into lane 2
    assert planner.leader_mask(state, target, x_bar, ref).all()
    released = planner.leader_mask(state, origin, x_bar, ref)
    assert released[0] == 1 and released[-1] == 0
    assert MPCDCBFPlanner(PlannerConfig()).leader_mask(state, origin, x_bar, ref).all()  # slack: never


@pytest.mark.parametrize("margin, unsolvable", [(0.0, True), (PlannerConfig().yaw_retry_margin, False)])
def test_an_infeasible_yaw_bound_is_widened_once(margin, unsolvable):
    """A committed pull-out track (the rule decider's lane-3-density-2.0 track 33, seed 100033): mid-change at
    1.8 s the ego speeds up from 17.0 to 17.4 m/s, its yaw bound tightens below the yaw the linearised model
    must pass through, and the QP is infeasible; solved again with the bound widened by yaw_retry_margin."""
    env = LARLEnv("lane-3-density-2.0", planner=get_planner_config("pull-out", yaw_retry_margin=margin))
    env.reset(seed=100033)
    flags = [env.step(action)[4]["unsolvable"] for action in [ACTION_LEFT] + [ACTION_KEEP] * 8]
    env.close()
    assert flags[-1] is unsolvable and not any(flags[:-1])
