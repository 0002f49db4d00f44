"""Shared fixtures: hand-made states and a highway-env scene whose vehicles a test places."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest
import torch

from larl.env import LARLEnv
from larl.metrics import STEP_FIELDS
from larl.policy.int4 import GROUP as Q4_GROUP
from larl.policy.weights import DecoderShape
from larl.state import TrafficState, VehicleState

if os.environ.get("PYTEST_XDIST_WORKER"):
    # one intra-op thread per test process: with `-n 2` on 2 cores, two processes of 2 OpenMP
    # threads each spin-wait on each other and run 10-40x slower
    torch.set_num_threads(1)


def vehicle(x: float, lane: int, vx: float = 25.0, vid: int = 1, dy: float = 0.0, vy: float = 0.0) -> VehicleState:
    """A 5 m × 2 m vehicle centred in ``lane`` (4 m lanes) plus ``dy``."""
    return VehicleState(x=x, y=4.0 * lane + dy, vx=vx, vy=vy, heading=0.0, lane=lane, id=vid)


def scene(ego: VehicleState, *others: VehicleState, lanes: int = 3, target_lane: int | None = None,
          time: float = 0.0) -> TrafficState:
    return TrafficState(ego=ego, others=tuple(others), lanes=lanes, lane_width=4.0, time=time,
                        target_lane=ego.lane if target_lane is None else target_lane)


def place(env: LARLEnv, ego: tuple[float, int, float], others: list[tuple[float, int, float]]) -> list:
    """Put the highway-env ego and plain kinematic vehicles at (x [m], lane, speed [m/s]).

    The others are ``highway_env`` ``Vehicle`` objects that hold whatever action a test gives
    them (no IDM), so the test scripts their motion. Returns them.
    """
    from highway_env.vehicle.kinematics import Vehicle

    hw = env.sim.env.unwrapped
    road, ego_vehicle = hw.road, hw.vehicle
    ego_vehicle.position = np.array([ego[0], 4.0 * ego[1]])
    ego_vehicle.heading, ego_vehicle.speed = 0.0, ego[2]
    ego_vehicle.on_state_update()
    placed = [Vehicle(road, np.array([x, 4.0 * lane]), 0.0, speed) for x, lane, speed in others]
    road.vehicles = [ego_vehicle, *placed]
    env.state = dataclasses.replace(env.sim.state(), target_lane=ego[1])
    env.actions.reset(env.state)
    return placed


@pytest.fixture
def empty_env():
    """A three-lane highway-env LARL environment with one background vehicle, reset."""
    env = LARLEnv("lane-3-density-1.0", vehicles_count=1)
    env.reset(seed=0)
    yield env
    env.close()


# hand-made step logs (test_metrics, test_taxonomy)
DT = 0.2


def step(k: int, **overrides) -> dict:
    """Step k of a plain track: 25 m/s in lane 1, no leader, nothing happening."""
    record = {key: 0.0 for key in STEP_FIELDS}
    record.update(time=DT * (k + 1), x=100.0 + 5.0 * (k + 1), y=4.0, speed=25.0, vx=25.0, lane=1, target_lane=1,
                  action=1, ttc=None, leader_gap=None, collision=False, unsolvable=False, offroad=False,
                  changing=False, aborted_change=False, planner_aborted=False, min_other_speed=20.0,
                  neighbours={}, collision_with=None, plan=None, decision_time=0.01, decided=True)
    record.update(overrides)
    return record


# the Q4_1 grid (test_int4, test_compiled)
def on_grid(weight: torch.Tensor, group: int = Q4_GROUP) -> torch.Tensor:
    """``weight`` rounded as Q4_1 does: per group of inputs, 16 levels from its minimum to its maximum."""
    n, k = weight.shape
    blocks = weight.reshape(n, k // group, group)
    low, high = blocks.amin(-1, keepdim=True), blocks.amax(-1, keepdim=True)
    scale = (high - low) / 15
    return (torch.round((blocks - low) / scale) * scale + low).reshape(n, k)


# a small random Llama: the compiled pass's graph and the trainable layers' caches are the same for any size
SHAPE = DecoderShape(hidden_size=64, n_layers=3, n_heads=4, n_kv_heads=2, head_dim=16, rms_norm_eps=1e-5,
                     rope_theta=10000.0)


def small_llama_weights(vocab: int = 64) -> dict[str, torch.Tensor]:
    generator = torch.Generator().manual_seed(0)

    def randn(*size: int, scale: float = 0.1) -> torch.Tensor:
        return torch.randn(*size, generator=generator) * scale

    d, kv, mlp = SHAPE.hidden_size, SHAPE.n_kv_heads * SHAPE.head_dim, 2 * SHAPE.hidden_size
    weights = {"model.embed_tokens.weight": randn(vocab, d, scale=1.0), "model.norm.weight": 1 + randn(d)}
    for i in range(SHAPE.n_layers):
        for name, size in (("input_layernorm", (d,)), ("post_attention_layernorm", (d,))):
            weights[f"model.layers.{i}.{name}.weight"] = 1 + randn(*size)
        for name, size in (("self_attn.q_proj", (d, d)), ("self_attn.k_proj", (kv, d)), ("self_attn.v_proj", (kv, d)),
                           ("self_attn.o_proj", (d, d)), ("mlp.gate_proj", (mlp, d)), ("mlp.up_proj", (mlp, d)),
                           ("mlp.down_proj", (d, mlp))):
            weights[f"model.layers.{i}.{name}.weight"] = randn(*size)
    return weights
