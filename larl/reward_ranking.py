"""How the LA-RL reward ranks four fixed behaviours on the same seeds (issue: "a reward you can see").

``python -m larl.reward_ranking --scenario lane-3-density-2.0 --seeds 10`` drives each behaviour on
the protocol's first seeds in highway-env and writes ``eval/results/reward_ranking.md`` (``--reward larl-room``:
``reward_ranking_larl-room.md``, the same with that reward, :class:`larl.reward.RoomReward`): the mean
return, each reward component's mean sum per episode (before δ_scal), lane changes, distance and
success. The behaviours:

- ``keep``: lane keep at every step;
- ``change-once``: at the first step, a change to the adjacent lane whose leader is farthest ahead
  (the faster lane), then lane keep;
- ``change-every-step``: a change request at every step, weaving across the road (toward one edge,
  then back): a new change starts as soon as the last one ends;
- ``rule``: the gap-acceptance overtaking rule (:class:`larl.deciders.RuleDecider`), the planner-only
  decider whose overtakes drive farther than lane keep in the protocol runs.

A driver ranks change-once at least as high as keep, weaving lowest, and an overtake that gains
distance above keep; so should the reward.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from larl.config import ACTION_KEEP, ACTION_LEFT, ACTION_RIGHT
from larl.deciders import RuleDecider
from larl.env import LARLEnv
from larl.paths import RESULTS
from larl.protocols import all_seeds
from larl.reward import LARL_COMPONENTS
from larl.state import TrafficState
from larl.stats import paired_difference
from larl.tables import markdown_table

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


def rule(state: TrafficState, step: int) -> int:
    return RuleDecider.action(state)


BEHAVIOURS: dict[str, Callable[[], Behaviour]] = {"keep": lambda: keep, "change-once": lambda: change_once,
                                                  "change-every-step": Weave, "rule": lambda: rule}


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


# the rewards made of LARL_COMPONENTS, by name (config.REWARDS) with their titles
RANKED_REWARDS = {"larl": "LA-RL", "larl-room": "LA-RL room (r_exp only toward more room)",
                  "larl-flow": "LA-RL flow (r_exp only toward more room, traffic no slower)"}


def rank(scenario: str, seeds: list[int], behaviours: list[str], reward: str = "larl") -> pd.DataFrame:
    """One row per (behaviour, seed): the results of :func:`drive` (the same seeds for each behaviour)."""
    env = LARLEnv(scenario, reward=reward)
    rows = []
    with tqdm(total=len(seeds) * len(behaviours), unit="episode", desc="reward ranking") as bar:
        for name in behaviours:
            for seed in seeds:
                env.reset(seed=seed)
                rows.append({"behaviour": name, "seed": seed, **drive(env, BEHAVIOURS[name](), env.state)})
                bar.update()
    env.close()
    return pd.DataFrame(rows)


def against_keep(episodes: pd.DataFrame) -> pd.DataFrame:
    """Each behaviour's paired difference from lane keep on the same seeds: return and distance [m], mean and
    95 % bootstrap interval."""
    by_seed = {name: group.set_index("seed").sort_index() for name, group in episodes.groupby("behaviour", sort=False)}
    keep_rows, rows = by_seed["keep"], []
    for name, group in by_seed.items():
        if name == "keep":
            continue
        row = {"behaviour": name}
        for column in ("return", "distance [m]"):
            mean, low, high = paired_difference(group[column], keep_rows.loc[group.index, column])
            row[f"{column} − keep"] = f"{mean:+.2f} [{low:+.2f}, {high:+.2f}]"
        rows.append(row)
    return pd.DataFrame(rows)


def rounded(table: pd.DataFrame, digits: int = 3) -> pd.DataFrame:
    """``table`` rounded to ``digits``; a sum that rounds to zero is 0.0, not −0.0 (adding +0.0 clears the sign)."""
    return table.round(digits) + 0.0


def default_out(behaviours: list[str], reward: str = "larl") -> Path:
    """``eval/results/reward_ranking.md`` for every behaviour, ``reward_ranking_<b1>_<b2>….md`` for a subset, with
    ``_<reward>`` before ``.md`` for a reward other than LA-RL's."""
    subset = "" if behaviours == list(BEHAVIOURS) else "_" + "_".join(behaviours)
    return RESULTS / f"reward_ranking{subset}{'' if reward == 'larl' else '_' + reward}.md"


def main(argv: list[str] | None = None) -> pd.DataFrame:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="lane-3-density-2.0")
    parser.add_argument("--seeds", type=int, default=10, help="the protocol's first N seeds")
    parser.add_argument("--behaviours", nargs="+", choices=list(BEHAVIOURS), default=list(BEHAVIOURS),
                        help="which fixed behaviours to drive (default: all)")
    parser.add_argument("--reward", choices=list(RANKED_REWARDS), default="larl",
                        help="the reward that ranks them (default: LA-RL's, the paper's)")
    parser.add_argument("--out", type=Path, help="default: eval/results/reward_ranking.md, or "
                        "reward_ranking_<behaviours>.md for a subset, with _<reward> for a reward other than LA-RL's")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    behaviours = list(dict.fromkeys(args.behaviours))
    out = args.out or default_out(behaviours, args.reward)
    seeds = list(all_seeds()[:args.seeds])
    episodes = rank(args.scenario, seeds, behaviours, args.reward)
    table = episodes.groupby("behaviour", sort=False).mean(numeric_only=True).drop(columns="seed")
    command = f"python -m larl.reward_ranking --scenario {args.scenario} --seeds {args.seeds}"
    if behaviours != list(BEHAVIOURS):
        command += " --behaviours " + " ".join(behaviours)
    if args.reward != "larl":
        command += f" --reward {args.reward}"
    if args.out is not None:
        command += f" --out {args.out}"
    text = [f"# The {RANKED_REWARDS[args.reward]} reward on {len(behaviours)} fixed behaviours: {args.scenario}, "
            f"highway-env, seeds {seeds[0]}..{seeds[-1]}",
            "", f"Produced by `{command}`. Means over the same {len(seeds)} seeds; components are sums per episode "
            "before δ_scal; the return is the sum of the scaled rewards R.", "",
            *markdown_table(rounded(table).reset_index()), ""]
    if "keep" in behaviours and len(behaviours) > 1 and len(seeds) > 1:
        text += ["Paired against lane keep on the same seeds (mean difference, 95 % bootstrap interval):", "",
                 *markdown_table(against_keep(episodes)), ""]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(text))
    print("\n".join(text))
    return table


if __name__ == "__main__":
    main()
