"""What every backend in ``larl.sims.REGISTRY`` must do (the ``Simulator`` protocol of ``larl/sims/base.py``),
checked on each of them by the same tests: a new adapter is conformant when these pass for it."""

from __future__ import annotations

import math

import pytest

from larl.config import CONTROL_STEP, EGO_INITIAL_SPEED, get_scenario
from larl.scene import Actor, Scene
from larl.sims import REGISTRY, make_simulator
from larl.state import Control, TrafficState

LIMITS = (-8.0, 3.0, 0.05)  # a_min, a_max [m/s²], steer_max [rad]
SIMULATORS = sorted(REGISTRY)


@pytest.fixture(params=SIMULATORS)
def sim(request):
    simulator = make_simulator(request.param, get_scenario("lane-3-density-2.0", vehicles_count=8), LIMITS)
    yield simulator
    simulator.close()


def rows(state: TrafficState) -> list[tuple]:
    return [state.ego.as_tuple(), *(v.as_tuple() for v in state.others), state.time, state.target_lane]


def test_reset_gives_a_state_in_larls_conventions_and_the_same_one_for_the_same_seed(sim):
    first = sim.reset(seed=3)
    assert (first.lanes, first.lane_width, first.time) == (3, 4.0, 0.0)
    ego = first.ego
    assert ego.id == 0 and first.target_lane == ego.lane == first.lane_of(ego.y)
    assert ego.vx == pytest.approx(EGO_INITIAL_SPEED, abs=1e-6) and ego.speed > 0  # forward: signed speed
    ids = [v.id for v in first.others]
    assert len(first.others) == 8 and len(set(ids)) == len(ids) and 0 not in ids
    half = first.lane_width / 2
    assert all(-half <= v.y <= (first.lanes - 1) * first.lane_width + half for v in (ego, *first.others))
    assert all(v.length > 0 and v.width > 0 for v in (ego, *first.others))
    assert rows(sim.reset(seed=3)) == rows(first)
    assert rows(sim.reset(seed=4)) != rows(first)


def test_a_step_advances_one_control_step_and_state_reports_the_same_scene(sim):
    sim.reset(seed=3)
    result = sim.step(Control(0.0, 0.0))
    assert result.state.time == pytest.approx(CONTROL_STEP)
    assert rows(sim.state()) == rows(result.state)
    assert isinstance(result.collision, bool) and isinstance(result.offroad, bool)
    assert not result.collision and not result.offroad and result.collision_partner is None
    assert result.info["control_clipped"] is False


def test_controls_pass_through_within_the_limits_are_clipped_outside_and_must_be_finite(sim):
    sim.reset(seed=3)
    start = sim.state().ego
    braked = sim.step(Control(-8.0, 0.0)).state.ego  # full braking reaches the ego in one step
    assert braked.vx == pytest.approx(start.vx - 8.0 * CONTROL_STEP, abs=0.05)
    assert sim.step(Control(-50.0, 0.3)).info["control_clipped"] is True
    with pytest.raises(ValueError, match="non-finite"):
        sim.step(Control(math.nan, 0.0))


def test_the_ego_never_drives_backwards(sim):
    sim.reset(seed=3)
    for _ in range(25):  # 5 s of full braking from 25 m/s: stopped after ~3.1 s
        state = sim.step(Control(-8.0, 0.0)).state
    assert state.ego.vx == pytest.approx(0.0, abs=1e-6) and state.ego.speed >= 0.0


def test_a_scene_is_realised_with_exactly_its_actors(sim):
    scene = Scene("conformance", 3, 10.0, Actor(1, 100.0, 25.0),
                  (Actor(1, 140.0, 20.0), Actor(0, 90.0, 28.0, length=12.0, width=2.5)))
    state = sim.reset_scene(scene)
    assert state.ego.id == 0 and state.ego.lane == 1 and state.ego.x == pytest.approx(100.0, abs=0.3)
    by_id = {v.id: v for v in state.others}
    assert sorted(by_id) == [1, 2]
    assert by_id[1].x == pytest.approx(140.0, abs=0.3) and by_id[1].lane == 1
    assert (by_id[2].length, by_id[2].width, by_id[2].lane) == (12.0, 2.5, 0)


def test_close_is_idempotent_and_a_closed_simulator_can_reset_again(sim):
    sim.reset(seed=0)
    sim.close()
    sim.close()
    assert sim.reset(seed=0).lanes == 3
