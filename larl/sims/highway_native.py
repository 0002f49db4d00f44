"""highway-env's own meta-action ego (``DiscreteMetaAction``, an ``MDPVehicle`` controlled at every
simulation frame): the reference that :mod:`larl.meta_actions` is measured against."""

from __future__ import annotations

from larl.config import ScenarioConfig
from larl.sims.highway import highway_env_config


def native_meta_action_track(scenario: ScenarioConfig, seed: int, actions: list[int]) -> list[tuple[float, ...]]:
    """(t [s], x [m], y [m], speed [m/s], heading [rad]) of highway-env's meta-action ego after each
    of ``actions`` (0 lane left, 1 idle, 2 lane right, 3 faster, 4 slower), on ``scenario`` from
    ``seed``; the episode stops early at a crash."""
    from highway_env.envs.highway_env import HighwayEnv

    env = HighwayEnv(config=highway_env_config(scenario, {"type": "DiscreteMetaAction"}))
    env.reset(seed=seed)
    track = []
    for action in actions:
        _, _, terminated, _, _ = env.step(action)
        ego = env.unwrapped.vehicle
        track.append((float(env.unwrapped.time), float(ego.position[0]), float(ego.position[1]), float(ego.speed),
                      float(ego.heading)))
        if terminated:
            break
    env.close()
    return track
