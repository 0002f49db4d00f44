"""How the LA-RL reward ranks three fixed behaviours on the same seeds (issue: "a reward you can see").

``python -m larl.reward_ranking --scenario lane-3-density-2.0 --seeds 10`` drives each behaviour on
the protocol's first seeds in highway-env and writes ``eval/results/reward_ranking.md``: the mean
return, each reward component's mean sum per episode (before δ_scal), lane changes, distance and
success. The behaviours:

- ``keep``: lane keep at every step;
- ``change-once``: at the first step, a change to the adjacent lane whose leader is farthest ahead
  (the faster lane), then lane keep;
- ``change-every-step``: a change request at every step, weaving across the road (toward one edge,
  then back): a new change starts as soon as the last one ends.

A driver ranks change-once at least as high as keep and weaving lowest; so should the reward.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from larl.config import ACTION_KEEP, ACTION_LEFT, ACTION_RIGHT
from larl.env import LARLEnv
from larl.paths import RESULTS
from larl.protocols import all_seeds
from larl.reward import LARL_COMPONENTS
from larl.state import TrafficState
from larl.tables import markdown_table

OUT = RESULTS / "reward_ranking.md"
Behaviour = Callable[[TrafficState, int], int]  # (state, step index) → action


def keep(state: TrafficState, step: int) -> int:
    return ACTION_KEEP


def change_once(state: TrafficState, step: int) -> int:
    """At step 0, toward the adjacent lane whose leader (by occupancy) is farthest ahead."""
    if step > 0:
        return ACTION_KEEP
    lane = state.lane_of(state.ego.y)

    def room(target: int) -> float:
        leader = state.leader(target, occupancy=True)
        return math.inf if leader is None else leader.x - state.ego.x

    options = [(room(lane + d), action) for d, action in ((-1, ACTION_LEFT), (1, ACTION_RIGHT))
               if 0 <= lane + d < state.lanes]
    return max(options)[1]


class Weave:
    """A change request at every step, toward one road edge and then back."""

    def __init__(self) -> None:
        self.direction = -1

    def __call__(self, state: TrafficState, step: int) -> int:
        if step == 0:
            self.direction = -1
        lane = state.lane_of(state.ego.y)
        if not state.changing and not 0 <= lane + self.direction < state.lanes:
            self.direction = -self.direction
        return ACTION_LEFT if self.direction < 0 else ACTION_RIGHT


BEHAVIOURS: dict[str, Callable[[], Behaviour]] = {"keep": lambda: keep, "change-once": lambda: change_once,
                                                  "change-every-step": Weave}


def drive(env: LARLEnv, behaviour: Behaviour, start: TrafficState) -> dict[str, float]:
    """One episode from the env's current ``start`` state: return, component sums, changes, outcome."""
    sums = dict.fromkeys(LARL_COMPONENTS, 0.0)
    total, changes, x0, state, step = 0.0, 0, start.ego.x, start, 0
    info: dict = {"collision": False}
    done = False
    while not done:
        _, reward, terminated, truncated, info = env.step(behaviour(state, step))
        state, step, total, done = env.state, step + 1, total + reward, terminated or truncated
        changes += int(info["started_change"])
        for name in sums:
            sums[name] += info["rewards"][name]
    return {"return": total, **sums, "changes started": changes, "distance [m]": state.ego.x - x0,
            "success": float(not info["collision"] and not info["offroad"])}


def rank(scenario: str, seeds: list[int]) -> pd.DataFrame:
    """Mean per behaviour over ``seeds`` (same seeds for each)."""
    env = LARLEnv(scenario)
    rows = []
    with tqdm(total=len(seeds) * len(BEHAVIOURS), unit="episode", desc="reward ranking") as bar:
        for name, make in BEHAVIOURS.items():
            for seed in seeds:
                env.reset(seed=seed)
                rows.append({"behaviour": name, "seed": seed, **drive(env, make(), env.state)})
                bar.update()
    env.close()
    return pd.DataFrame(rows).groupby("behaviour", sort=False).mean(numeric_only=True).drop(columns="seed")


def main(argv: list[str] | None = None) -> pd.DataFrame:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="lane-3-density-2.0")
    parser.add_argument("--seeds", type=int, default=10, help="the protocol's first N seeds")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    seeds = list(all_seeds()[:args.seeds])
    table = rank(args.scenario, seeds)
    command = f"python -m larl.reward_ranking --scenario {args.scenario} --seeds {args.seeds}"
    text = [f"# The LA-RL reward on three fixed behaviours: {args.scenario}, highway-env, "
            f"seeds {seeds[0]}..{seeds[-1]}",
            "", f"Produced by `{command}`. Means over the same {len(seeds)} seeds; components are sums per episode "
            "before δ_scal; the return is the sum of the scaled rewards R.", "",
            *markdown_table(table.round(3).reset_index()), ""]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(text))
    print("\n".join(text))
    return table


if __name__ == "__main__":
    main()
