"""The planning model against highway-env's own vehicle integration."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.vehicle.kinematics import Vehicle

from larl.config import PlannerConfig
from larl.planner.mpc_dcbf import _linearised_step
from larl.vehicle_model import integrate

CONTROLS = [(1.5, 0.03), (-3.0, -0.05), (0.0, 0.02), (2.0, -0.01), (-1.0, 0.04)]


def _highway_env_rollout(dt: float = 0.2, substeps: int = 3) -> np.ndarray:
    vehicle = Vehicle(road=None, position=np.array([0.0, 4.0]), heading=0.0, speed=25.0)
    states = []
    for a, delta in CONTROLS:
        vehicle.act({"acceleration": a, "steering": delta})
        for _ in range(substeps):
            vehicle.step(dt / substeps)
        states.append([*vehicle.position, vehicle.speed, vehicle.heading])
    return np.array(states)


def _model_rollout(model: str, substeps: int) -> np.ndarray:
    state, states = np.array([0.0, 4.0, 25.0, 0.0]), []
    for control in CONTROLS:
        state = integrate(model, state, control, 0.2, substeps, 5.0)
        states.append(state)
    return np.array(states)


def test_cog_model_reproduces_highway_env_exactly():
    np.testing.assert_allclose(_model_rollout("bicycle-cog", 3), _highway_env_rollout(), atol=1e-9)


def test_measured_mismatch_of_the_candidate_planning_models():
    """The paper's rear-axle model over one Euler step misses most of the plant's lateral motion."""
    truth = _highway_env_rollout()
    lateral_error = {(m, n): np.abs(_model_rollout(m, n)[:, 1] - truth[:, 1]).max()
                     for m in ("bicycle-cog", "bicycle-rear") for n in (1, 3)}
    lateral_motion = np.abs(truth[:, 1] - 4.0).max()  # [m] over 1 s of ordinary steering
    assert lateral_error[("bicycle-cog", 3)] < 1e-9
    assert lateral_error[("bicycle-rear", 1)] > 0.9 * lateral_motion  # the paper's Eq. (kinematic), one step
    assert lateral_error[("bicycle-rear", 3)] > 0.5 * lateral_motion  # no slip angle: still wrong when refined
    assert lateral_error[("bicycle-cog", 1)] > 0.3 * lateral_motion  # one 0.2-s step is too coarse


def test_linearisation_is_exact_at_the_operating_point():
    cfg = PlannerConfig()
    step = _linearised_step(cfg.planning_model, cfg.wheelbase, cfg.dt, cfg.substeps)
    x, u = np.array([10.0, 4.0, 24.0, 0.02]), np.array([1.0, 0.03])
    a_bar, b_bar, c_bar = (np.asarray(m) for m in step(x, u))
    predicted = a_bar @ x + b_bar @ u + c_bar.ravel()
    np.testing.assert_allclose(predicted, integrate(cfg.planning_model, x, tuple(u), cfg.dt, cfg.substeps,
                                                    cfg.wheelbase), atol=1e-12)
    # and a small deviation from the operating point stays accurate to first order
    dx = np.array([0.0, 0.1, 0.5, 0.01])
    exact = integrate(cfg.planning_model, x + dx, tuple(u), cfg.dt, cfg.substeps, cfg.wheelbase)
    assert np.abs(a_bar @ (x + dx) + b_bar @ u + c_bar.ravel() - exact).max() == pytest.approx(0, abs=2e-3)
