"""highway-env's observations built from the simulator-neutral state equal highway-env's own."""

from __future__ import annotations

import numpy as np
import pytest

from larl.config import ACTION_KEEP, ACTION_LEFT, ACTION_RIGHT
from larl.env import LARLEnv
from larl.observations import KinematicsConfig, kinematics


@pytest.mark.parametrize("options", [{}, {"vehicles_count": 8, "see_behind": True},
                                     {"features": ("presence", "x", "y", "vx", "vy", "cos_h", "sin_h"),
                                      "absolute": True, "normalize": False}])
def test_kinematics_equals_highway_envs_own_through_lane_changes(options):
    from highway_env.envs.common.observation import KinematicObservation

    env = LARLEnv("lane-3-density-2.0")
    env.reset(seed=3)
    config = KinematicsConfig(**options)
    theirs = KinematicObservation(env.sim.env.unwrapped, **{k: list(v) if isinstance(v, tuple) else v
                                                            for k, v in options.items()})
    actions = [ACTION_LEFT] * 15 + [ACTION_KEEP] * 10 + [ACTION_RIGHT] * 15  # steering: heading ≠ motion
    for action in actions:
        env.step(action)
        np.testing.assert_allclose(kinematics(env.sim.state(), config), theirs.observe(), rtol=0, atol=2e-6)
    env.close()


def test_kinematics_pads_missing_vehicles_and_rejects_unknown_features():
    env = LARLEnv("lane-3-density-1.0", vehicles_count=1)
    env.reset(seed=0)
    obs = kinematics(env.state, KinematicsConfig(vehicles_count=5))
    assert obs.shape == (5, 5) and obs.dtype == np.float32 and obs[0, 0] == 1.0 and not obs[2:].any()
    env.close()
    with pytest.raises(ValueError, match="unsupported Kinematics feature"):
        KinematicsConfig(features=("presence", "lat_off"))


def test_grayscale_raster_equals_highway_envs_own_frames():
    from highway_env.envs.common.observation import GrayscaleObservation
    from highway_env.vehicle.graphics import VehicleGraphics

    from larl.sims.highway_raster import GrayscaleRaster, RasterConfig

    env = LARLEnv("lane-3-density-2.0")
    env.reset(seed=5)
    hw = env.sim.env.unwrapped
    hw.vehicle.color = VehicleGraphics.EGO_COLOR  # larl's ego is a plain Vehicle; highway-v0's an MDPVehicle
    config = RasterConfig()
    theirs = GrayscaleObservation(hw, observation_shape=config.observation_shape, stack_size=config.stack_size,
                                  weights=list(config.weights), scaling=config.scaling)
    ours = GrayscaleRaster(3, config)
    for action in [ACTION_LEFT] * 6 + [ACTION_KEEP] * 4:
        env.step(action)
        expected = theirs.observe()
        got = ours.observe(env.sim.state())
        assert got.shape == expected.shape == (4, 128, 64)
        assert np.array_equal(got, expected)
    assert len(np.unique(got[-1])) > 2  # road, lane marks and vehicles: not a blank frame
    env.close()
    with pytest.raises(ValueError, match="px high"):
        GrayscaleRaster(12, config)
