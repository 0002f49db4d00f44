"""The vectorised highway-env road gives the stock road's dynamics bit for bit."""

from __future__ import annotations

import math

from larl.config import get_scenario
from larl.sims.highway import HighwaySimulator
from larl.sims.highway_road import ForwardOnlyRoad, ForwardOnlyVectorisedRoad
from larl.state import Control

LIMITS = (-6.0, 3.0, 0.05)


def _snapshot(sim: HighwaySimulator) -> list[tuple]:
    """Every vehicle's full kinematic and behavioural state, as exact floats."""
    return [(tuple(v.position), v.heading, v.speed, v.lane_index, getattr(v, "target_lane_index", None),
             v.crashed, repr(v.impact), tuple(sorted(v.action.items())))
            for v in sim.env.unwrapped.road.vehicles]


def test_vectorised_road_steps_exactly_like_highway_envs_road():
    scenario = get_scenario("lane-5-density-3.0")
    stock = HighwaySimulator(scenario, LIMITS, vectorised_road=False)
    fast = HighwaySimulator(scenario, LIMITS)
    lane_changes = crashes = 0
    for seed in (0, 1):
        stock.reset(seed=seed)
        fast.reset(seed=seed)
        assert type(stock.env.unwrapped.road) is ForwardOnlyRoad
        assert type(fast.env.unwrapped.road) is ForwardOnlyVectorisedRoad
        before = _snapshot(stock)
        assert _snapshot(fast) == before
        for k in range(60):
            # full throttle into the traffic ahead with a weave across lanes: leaders, followers on
            # other lanes (MOBIL) and collisions all get exercised
            control = Control(3.0, 0.03 * math.sin(k / 4))
            stock_result, fast_result = stock.step(control), fast.step(control)
            after = _snapshot(stock)
            assert _snapshot(fast) == after, f"seed {seed}, step {k}"
            assert fast_result == stock_result
            lane_changes += sum(a[3] != b[3] for a, b in zip(after[1:], before[1:], strict=True))
            before = after
        crashes += stock_result.collision
    stock.close()
    fast.close()
    assert lane_changes > 0 and crashes > 0  # both code paths were exercised
