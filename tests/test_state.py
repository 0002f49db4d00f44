from __future__ import annotations

import math

import numpy as np
import pytest

from larl.state import TrafficState, VehicleState, decode, encode, observation_size
from tests.conftest import scene, vehicle


def _random_state(rng: np.random.Generator, n_others: int) -> TrafficState:
    others = tuple(VehicleState(*rng.normal(size=5) * [300, 4, 25, 1, 0.1], lane=int(rng.integers(3)),
                                length=float(rng.uniform(4, 6)), width=2.0, id=i + 1) for i in range(n_others))
    ego = VehicleState(1234.567891, 4.1, 24.3, -0.2, 0.01, 1, id=0)
    return TrafficState(ego, others, 3, 4.0, 12.4, 2)


def test_encoding_is_an_exact_inverse():
    state = _random_state(np.random.default_rng(0), 7)
    obs = encode(state, max_vehicles=10)
    assert obs.shape == (observation_size(10),) and obs.dtype == np.float64
    back = decode(obs)
    assert back.ego == state.ego and (back.time, back.lanes, back.lane_width, back.target_lane) == (12.4, 3, 4.0, 2)
    key = lambda v: v.id  # noqa: E731
    assert sorted(back.others, key=key) == sorted(state.others, key=key)


def test_encoding_keeps_the_k_nearest_nearest_first():
    ego = vehicle(0.0, 1, vid=0)
    others = [vehicle(x, 1, vid=i + 1) for i, x in enumerate([90.0, -10.0, 30.0, 200.0])]
    back = decode(encode(scene(ego, *others), max_vehicles=2))
    assert [v.x for v in back.others] == [-10.0, 30.0]


def test_non_finite_state_is_rejected():
    with pytest.raises(ValueError, match="non-finite"):
        scene(vehicle(0.0, 1, vid=0), vehicle(math.nan, 1))


def test_lane_convention_and_neighbours():
    ego = vehicle(100.0, 1, vid=0)
    s = scene(ego, vehicle(130.0, 1, vid=1), vehicle(160.0, 1, vid=2), vehicle(90.0, 1, vid=3),
              vehicle(105.0, 0, vid=4))
    assert s.lane_center(2) == 8.0 and s.lane_of(5.9) == 1 and s.lane_of(6.1) == 2 and s.lane_of(-3.0) == 0
    assert s.leader(1).id == 1 and s.follower(1).id == 3 and s.leader(0).id == 4 and s.leader(2) is None
    assert s.on_road() and not s.on_road(vehicle(0.0, 1, dy=6.5))
