"""Evaluation throughput (``make bench-eval``): the LA-RL decider + planner against the simulator alone.

The same tracks (``lane-4-density-2.0``, highway-env, protocol seeds) driven several ways in one
run, in one process, by :class:`larl.evaluate.Driver`: the constant action "lane keep" (planner +
simulator), and the LA-RL checkpoint with decisions batched across 1, 4, 8 and all tracks, and
across all tracks with ``--compile`` (compilation in the warm-up, outside the timing). For
each: decisions per second, and the share of wall time over the simulator's own time (the
target: decider + planner add at most 25 % over the simulator when decisions are batched).

Writes ``eval/results/bench_eval.{md,json}`` and the README block.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from larl.benchmarks.common import machine, write_report
from larl.evaluate import DEFAULT_CHECKPOINT, Driver, RunSpec, Track
from larl.protocols import all_seeds

SCENARIO = "lane-4-density-2.0"


def timed_run(decider: str, tracks: list[Track], batch: int, duration: float,
              compile: bool = False) -> dict[str, float]:
    """Drive ``tracks`` in groups of ``batch``; wall, simulator and planner seconds, decisions."""
    spec = RunSpec(sim="highway", decider=decider, checkpoint=str(DEFAULT_CHECKPOINT) if decider == "larl" else None,
                   planner="slack", duration=duration, compile=compile)
    driver = Driver(spec)
    totals = {"simulator": 0.0, "planner": 0.0, "decisions": 0}
    for env in driver.envs_for(SCENARIO, batch):
        def timed_step(action, env=env, step=env.step):
            out = step(action)
            totals["simulator"] += env.last_timing["simulator"]
            totals["planner"] += env.last_timing["planner"]
            totals["decisions"] += 1
            return out
        env.step = timed_step
    driver.drive(tracks[:1], lambda _: None)  # warm-up: model load, first solves (and batch-1 compilation)
    if batch > 1:  # and the batched path (for --compile: its graph's compilation)
        env = driver.envs_for(SCENARIO, 1)[0]
        driver.decider.decide(np.stack([env.reset(seed=0)[0]] * batch))
    totals.update(simulator=0.0, planner=0.0, decisions=0)
    start = time.perf_counter()
    for i in range(0, len(tracks), batch):
        driver.drive(tracks[i:i + batch], lambda _: None)
    totals["wall"] = time.perf_counter() - start
    driver.close()
    return totals


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tracks", type=int, default=16)
    parser.add_argument("--duration", type=float, default=10.0, help="track length [s]")
    args = parser.parse_args()
    tracks = [Track(SCENARIO, i, seed) for i, seed in enumerate(all_seeds()[:args.tracks])]
    runs = {"constant lane keep": timed_run("keep", tracks, args.tracks, args.duration)}
    for batch in sorted({1, 4, 8, args.tracks}):
        runs[f"LA-RL, batch {batch}" if batch == 1 else f"LA-RL, batched across {batch} tracks"] = \
            timed_run("larl", tracks, batch, args.duration)
    runs[f"LA-RL --compile, batched across {args.tracks} tracks"] = \
        timed_run("larl", tracks, args.tracks, args.duration, compile=True)
    rows = []
    for name, r in runs.items():
        overhead = (r["wall"] - r["simulator"]) / r["simulator"]
        rows.append(f"| {name} | {r['decisions'] / r['wall']:.1f} | {1e3 * r['simulator'] / r['decisions']:.1f} | "
                    f"{1e3 * r['planner'] / r['decisions']:.1f} | {1e3 * r['wall'] / r['decisions']:.1f} | "
                    f"{overhead:+.0%} |")
    best = min((name for name in runs if "batched" in name),
               key=lambda name: runs[name]["wall"] / runs[name]["simulator"])
    overhead = (runs[best]["wall"] - runs[best]["simulator"]) / runs[best]["simulator"]
    lines = [
        "# Evaluation throughput (`make bench-eval`)",
        "",
        f"Machine: {machine()}. Command: `make bench-eval` (`python -m larl.benchmarks.evaluation`).",
        f"{args.tracks} tracks of `{SCENARIO}` in highway-env, {args.duration:.0f} s each, one process.",
        "",
        "| decider | decisions/s | simulator [ms/step] | planner [ms/step] | wall [ms/step] | wall over simulator |",
        "|---|---|---|---|---|---|",
        *rows,
        "",
        f"Best ({best.removeprefix('LA-RL').lstrip(', ')}): decider + planner add **{overhead:.0%}** over the "
        f"simulator's own time (target ≤ 25 %: {'met' if overhead <= 0.25 else 'not met'}).",
    ]
    write_report("bench_eval", lines, {"machine": machine(), "runs": runs, "tracks": args.tracks,
                                       "duration_s": args.duration})


if __name__ == "__main__":
    main()
