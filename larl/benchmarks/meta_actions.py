"""larl's meta-action controller against highway-env's own meta-action vehicle
(``python -m larl.benchmarks.meta_actions``): the same seeds and actions, the ego's trajectory.

Writes ``eval/results/meta_actions.md``: per seed (with few background vehicles: the fixed actions
are blind), the largest differences of the ego's x, y and speed, up to the first crash of either,
and the time each takes to finish its first lane change (|y − target centre| < 0.3 m).
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd

from larl.config import LANE_REACHED_TOL, get_scenario
from larl.env import LARLEnv
from larl.meta_actions import FASTER, IDLE, LANE_LEFT, LANE_RIGHT, SLOWER
from larl.paths import RESULTS
from larl.sims.highway_native import native_meta_action_track
from larl.tables import markdown_table

OUT = RESULTS / "meta_actions.md"
# 20 s at 5 Hz: a change left at 1 s, faster at 5 s, a change right at 9 s, slower at 14 s
ACTIONS = [IDLE] * 5 + [LANE_LEFT] + [IDLE] * 14 + [FASTER] + [IDLE] * 19 + [LANE_RIGHT] + [IDLE] * 24 + [SLOWER] \
    + [IDLE] * 35


def larl_track(scenario: str, seed: int, actions: list[int], vehicles: int) -> list[tuple[float, ...]]:
    env = LARLEnv(scenario, actions="meta", vehicles_count=vehicles)
    env.reset(seed=seed)
    track = []
    for action in actions:
        _, _, terminated, _, _ = env.step(action)
        ego = env.state.ego
        track.append((env.state.time, ego.x, ego.y, ego.speed, ego.heading))
        if terminated:
            break
    env.close()
    return track


def change_time(track: np.ndarray, start_step: int, lane_width: float = 4.0) -> float:
    """Seconds from ``start_step`` until y settles within LANE_REACHED_TOL of a lane centre it left."""
    y0 = track[start_step, 2]
    for k in range(start_step + 1, len(track)):
        y = track[k, 2]
        if abs(y - y0) > lane_width / 2 and abs(y - round(y / lane_width) * lane_width) < LANE_REACHED_TOL:
            return float(track[k, 0] - track[start_step, 0])
    return float("nan")


def compare(scenario: str, seeds: list[int], vehicles: int) -> pd.DataFrame:
    rows = []
    for seed in seeds:
        ours = np.array(larl_track(scenario, seed, ACTIONS, vehicles))
        theirs = np.array(native_meta_action_track(get_scenario(scenario, vehicles_count=vehicles), seed, ACTIONS))
        n = min(len(ours), len(theirs))
        d = np.abs(ours[:n] - theirs[:n])
        start = ACTIONS.index(LANE_LEFT) - 1
        rows.append({"seed": seed, "steps compared": n, "max |Δx| [m]": f"{d[:, 1].max():.2f}",
                     "max |Δy| [m]": f"{d[:, 2].max():.2f}", "max |Δv| [m/s]": f"{d[:, 3].max():.2f}",
                     "lane change, larl [s]": f"{change_time(ours, start):.1f}",
                     "lane change, highway-env [s]": f"{change_time(theirs, start):.1f}"})
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> pd.DataFrame:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="lane-3-density-1.0")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--vehicles", type=int, default=5, help="background vehicles (few: fixed actions are blind)")
    args = parser.parse_args(argv)
    table = compare(args.scenario, list(range(args.seeds)), args.vehicles)
    lines = ["# Meta-action controller: larl's port vs highway-env's own vehicle", "",
             f"Command: `python -m larl.benchmarks.meta_actions --scenario {args.scenario} --seeds {args.seeds} "
             f"--vehicles {args.vehicles}`. "
             "The same seeds and 20 s of actions (a change left at 1 s, faster at 5 s, a change right at 9 s, "
             "slower at 14 s); highway-env controls its ego at every 1/15-s frame with unbounded acceleration, "
             "larl once per 0.2-s step within the ego's limits [−8, 3] m/s².", "", *markdown_table(table), ""]
    OUT.write_text("\n".join(lines))
    print("\n".join(lines))
    return table


if __name__ == "__main__":
    main()
