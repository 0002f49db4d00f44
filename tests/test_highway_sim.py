"""The highway-env backend: units, conventions, collisions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from larl.config import get_scenario
from larl.sims import make_simulator
from larl.state import Control

LIMITS = (-6.0, 3.0, 0.05)


@pytest.fixture
def sim():
    simulator = make_simulator("highway", get_scenario("lane-3-density-1.0", vehicles_count=3), LIMITS)
    simulator.reset(seed=1)
    yield simulator
    simulator.close()


def test_physical_controls_reach_the_vehicle_unchanged(sim):
    for control in (Control(-5.123, 0.0321), Control(2.5, -0.04), Control(0.0, 0.0)):
        result = sim.step(control)
        action = sim.env.unwrapped.vehicle.action
        assert action["acceleration"] == pytest.approx(control.acceleration, abs=1e-12)
        assert action["steering"] == pytest.approx(control.steering, abs=1e-12)
        assert not result.info["control_clipped"]


def test_out_of_range_control_is_clipped_and_reported(sim):
    result = sim.step(Control(-20.0, 0.3))
    action = sim.env.unwrapped.vehicle.action
    assert (action["acceleration"], action["steering"]) == pytest.approx((-6.0, 0.05))
    assert result.info["control_clipped"]


def test_non_finite_control_is_an_error(sim):
    with pytest.raises(ValueError, match="non-finite"):
        sim.step(Control(math.nan, 0.0))


def test_state_follows_larl_conventions(sim):
    for _ in range(3):
        state = sim.step(Control(0.0, 0.03)).state  # steer right: +y, positive heading
    ego = state.ego
    assert ego.heading > 0 and ego.vy > 0 and ego.vx > 0
    # velocity includes the slip angle β = atan(tan δ / 2) that highway-env's own `velocity` omits
    assert math.atan2(ego.vy, ego.vx) == pytest.approx(ego.heading + math.atan(math.tan(0.03) / 2))
    assert ego.lane == state.lane_of(ego.y) and state.lanes == 3 and state.lane_width == 4.0
    assert state.time == pytest.approx(0.6)
    assert len({v.id for v in state.others} | {ego.id}) == 4


def test_collision_is_reported(sim):
    hw = sim.env.unwrapped
    other = hw.road.vehicles[1]
    other.position = hw.vehicle.position + np.array([6.0, 0.0])
    other.speed = 0.0
    other.target_speed = 0.0
    result = sim.step(Control(3.0, 0.0))
    assert result.collision


def test_offroad_is_reported(sim):
    hw = sim.env.unwrapped
    hw.vehicle.position = np.array([hw.vehicle.position[0], -4.5])
    hw.vehicle.on_state_update()
    assert sim.step(Control(0.0, 0.0)).offroad


def test_unknown_simulator_is_an_error():
    from larl.config import SIMULATORS
    from larl.sims import REGISTRY

    assert tuple(REGISTRY) == SIMULATORS  # every simulator the configuration names is registered
    with pytest.raises(ValueError, match="carla"):
        make_simulator("carla", get_scenario("lane-3-density-1.0"), LIMITS)
