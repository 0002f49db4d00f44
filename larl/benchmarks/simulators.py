"""Simulator benchmark (``make bench-sims``): one control step of SUMO vs highway-env.

The same scenario (``lane-4-density-2.0``, 50 background vehicles) and the same seeds (so the
same initial traffic) in both backends, driven by the MPC-DCBF planner with "lane keep"; the
simulator's share of each env step (``env.last_timing["simulator"]``: 0.2 s of traffic, 3
highway-env frames or 4 SUMO steps) and the whole env step, medians over all steps, in one run;
highway-env both with larl's ``VectorisedRoad`` (the default; the same dynamics bit for bit) and
with its stock ``Road``.

Writes ``eval/results/bench_sims.{md,json}`` and the README block.
"""

from __future__ import annotations

import argparse

from tqdm import tqdm

from larl.benchmarks.common import machine, summary_ms, write_report
from larl.config import ACTION_KEEP
from larl.env import LARLEnv

SCENARIO = "lane-4-density-2.0"
STOCK = "highway (stock Road)"  # highway-env with its own Road instead of larl's VectorisedRoad


def step_times(simulator: str, seeds: list[int]) -> dict[str, list[float]]:
    env = LARLEnv(SCENARIO, simulator="highway" if simulator == STOCK else simulator)
    if simulator == STOCK:
        env.sim.vectorised_road = False  # read at every reset
    times: dict[str, list[float]] = {"simulator": [], "planner": []}
    try:
        for seed in tqdm(seeds, desc=simulator):
            env.reset(seed=seed)
            done = False
            while not done:
                _, _, terminated, truncated, _ = env.step(ACTION_KEEP)
                times["simulator"].append(env.last_timing["simulator"])
                times["planner"].append(env.last_timing["planner"])
                done = terminated or truncated
    finally:
        env.close()
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3, help="30-s episodes per simulator")
    args = parser.parse_args()
    seeds = list(range(args.episodes))
    simulators = ("highway", STOCK, "sumo")
    results = {sim: {part: summary_ms(t) for part, t in step_times(sim, seeds).items()} for sim in simulators}
    hw, stock, sumo = (results[sim]["simulator"] for sim in simulators)
    lines = [
        "# Simulator benchmark (`make bench-sims`)",
        "",
        f"Machine: {machine()}. Command: `make bench-sims` (`python -m larl.benchmarks.simulators`).",
        f"`{SCENARIO}`, 50 background vehicles, seeds 0-{args.episodes - 1} (identical initial traffic in both), "
        "planner with lane keep.",
        "",
        "| simulator | simulator time per 0.2-s step, median [ms] | p95 [ms] | planner median [ms] | steps |",
        "|---|---|---|---|---|",
        *[f"| {sim} | {r['simulator']['median_ms']:.2f} | {r['simulator']['p95_ms']:.2f} | "
          f"{r['planner']['median_ms']:.2f} | {r['simulator']['n']} |" for sim, r in results.items()],
        "",
        f"SUMO (libsumo) steps the same traffic **{hw['median_ms'] / sumo['median_ms']:.0f}x** faster than highway-env "
        f"({sumo['median_ms']:.2f} ms vs {hw['median_ms']:.1f} ms per control step, medians).",
        f"larl's vectorised highway-env road steps **{stock['median_ms'] / hw['median_ms']:.1f}x** faster than "
        f"highway-env's stock `Road` ({hw['median_ms']:.1f} ms vs {stock['median_ms']:.1f} ms), with identical "
        "dynamics (`tests/test_highway_road.py`).",
    ]
    write_report("bench_sims", lines, {"machine": machine(), "scenario": SCENARIO, "seeds": seeds, "results": results})


if __name__ == "__main__":
    main()
