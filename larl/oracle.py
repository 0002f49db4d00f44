"""The spawn oracle: is a seed's initial scene survivable in lane at all?

highway-env's benchmark spawn (kept as it is) can put the 25-m/s ego a few metres behind a
slower car. The oracle drives the seed's episode open loop with the strongest in-lane response
there is: **maximum braking from t = 0** (``a_min`` of the ego's limits from the first step, the
lane-centre PD steering of the planner's fallback), the traffic driven by the simulator itself,
for ``SPAWN_ORACLE_HORIZON`` seconds. Every vehicle starts ahead of the ego (the spawn places the
ego behind all of them), so no in-lane manoeuvre does better than braking hardest: a collision
under it means no decider can survive in lane, and the track counts as *unsurvivable*.
"""

from __future__ import annotations

import math

from larl.config import SPAWN_ORACLE_HORIZON, PlannerConfig
from larl.planner.mpc_dcbf import brake_in_lane
from larl.sims.base import Simulator


def spawn_survivable(sim: Simulator, seed: int, planner: PlannerConfig,
                     horizon: float = SPAWN_ORACLE_HORIZON) -> bool:
    """Whether maximum in-lane braking from t = 0 avoids every collision for ``horizon`` [s] in
    ``sim``'s episode for ``seed`` (the simulator is left in that episode; reset it afterwards)."""
    state = sim.reset(seed=seed)
    lane = state.lane_of(state.ego.y)
    for _ in range(math.ceil(horizon / sim.scenario.dt)):
        result = sim.step(brake_in_lane(state, lane, planner.a_min, planner))
        if result.collision:
            return False
        state = result.state
    return True
