"""Evaluation throughput (``make bench-eval``): the LA-RL decider + planner against the simulator alone.

The same tracks (``lane-4-density-2.0``, highway-env, protocol seeds) driven several ways in one
run, in one process, by :class:`larl.evaluate.Driver`: the constant action "lane keep" (planner +
simulator), and the LA-RL checkpoint with decisions batched across 1, 4, 8 and all tracks, and
across all tracks with ``--compile`` (compilation in the warm-up, outside the timing). For
each: decisions per second, and the share of wall time over the simulator's own time (the
target: decider + planner add at most 25 % over the simulator when decisions are batched).

Then what the target asks of the decider: its budget per decision (25 % of the simulator's time,
less what planner and wrapper take in the constant-action run), against the least time the
frozen layers' matrix products of a decision can take on this machine — the new (not reused)
suffix tokens the batched ``--compile`` run computed per decision, 2 FLOP per weight each, at
the best bf16 matmul rate measured here in the same run (oneDNN, pre-packed weights, the
frozen layers' own matrices) for the run's real rows per call and for large batches; and the
frozen pass on synthetic suffixes that change only in their last few tokens (``NEW_TOKENS``: what a
scenario text that changes less would cost).

Writes ``eval/results/bench_eval.{md,json}`` and the README block.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from larl.benchmarks.common import contention_sentence, cpu_contention, cpu_ticks, machine, write_report
from larl.deciders import decider_info
from larl.evaluate import Driver, RunSpec, Track, default_checkpoint
from larl.policy.backbone import Backbone
from larl.policy.llama import MATRICES, pack_weight, packed_linear
from larl.protocols import all_seeds

SCENARIO = "lane-4-density-2.0"
TARGET = 0.25  # decider + planner over the simulator's own time
LARGE_ROWS = (1024, 2048, 4096)  # token rows of a matmul as a large batch would have them
SUFFIX_TOKENS = 88  # length of the synthetic suffixes of frozen_pass_ms (a scenario text's order)
NEW_TOKENS = (15, 5, 2)  # tokens per suffix that frozen_pass_ms recomputes


def count_new_tokens(backbone: Backbone, totals: dict) -> None:
    """Add to ``totals["new_tokens"]`` the suffix tokens each frozen pass computes (not reused)."""
    frozen_sequences = backbone.frozen_sequences

    def counted(suffixes):
        out = frozen_sequences(suffixes)
        totals["new_tokens"] += sum(map(len, suffixes)) - backbone.reused_tokens
        totals["frozen_calls"] += 1
        return out
    backbone.frozen_sequences = counted


def frozen_matrix_flops(backbone: Backbone) -> float:
    """FLOPs of the frozen layers' weight-matrix products for one token (2 per weight)."""
    return 2.0 * sum(getattr(block, name).numel() for block in backbone.frozen for name in MATRICES)


def matmul_rate(backbone: Backbone, rows: int, repeats: int = 15) -> float:
    """This machine's bf16 matmul rate [FLOP/s] on one frozen layer's weight matrices for ``rows``
    tokens (oneDNN with pre-packed weights; median time of the layer's products)."""
    block = backbone.frozen[0]
    weights = [getattr(block, name).detach().to(torch.bfloat16) for name in MATRICES]
    inputs = [torch.randn(rows, w.shape[1], dtype=torch.bfloat16) for w in weights]
    packed = [pack_weight(w, rows) for w in weights]

    def layer() -> None:
        for x, w in zip(inputs, packed, strict=True):
            packed_linear(x, w)
    layer()
    seconds = []
    for _ in range(repeats):
        start = time.perf_counter()
        layer()
        seconds.append(time.perf_counter() - start)
    return 2.0 * rows * sum(w.numel() for w in weights) / float(np.median(seconds))


def timed_run(decider: str, tracks: list[Track], batch: int, duration: float,
              compile: bool = False) -> dict:
    """Drive ``tracks`` in groups of ``batch``; wall, simulator and planner seconds, decisions, the
    frozen layers' new tokens and calls (and, compiled, the backbone, for :func:`requirement`)."""
    checkpoint = str(default_checkpoint(decider, [SCENARIO])) if decider_info(decider).checkpoint else None
    spec = RunSpec(sim="highway", decider=decider, checkpoint=checkpoint,
                   planner="slack", duration=duration, compile=compile)
    driver = Driver(spec)
    totals = {"new_tokens": 0, "frozen_calls": 0}
    envs = driver.envs_for(SCENARIO, batch)
    driver.drive(tracks[:1], lambda _: None)  # warm-up: model load, first solves (and batch-1 compilation)
    if batch > 1:  # and the batched path (for --compile: its graph's compilation)
        driver.decider.decide(np.stack([envs[0].reset(seed=0)[0]] * batch))
    before = [dict(env.timing_totals) for env in envs]
    if decider == "larl":
        count_new_tokens(driver.decider.policy.features_extractor.backbone, totals)
    start = time.perf_counter()
    for i in range(0, len(tracks), batch):
        driver.drive(tracks[i:i + batch], lambda _: None)
    totals["wall"] = time.perf_counter() - start
    for key, part in (("simulator", "simulator"), ("planner", "planner"), ("decisions", "steps")):
        totals[key] = sum(env.timing_totals[part] - was[part] for env, was in zip(envs, before, strict=True))
    if compile:  # for requirement()
        totals["backbone"] = driver.decider.policy.features_extractor.backbone
    driver.close()
    return totals


def frozen_pass_ms(backbone: Backbone, batch: int, new: int, repeats: int = 15) -> float:
    """Median time [ms] per decision of the frozen layers on ``batch`` synthetic suffixes of which
    the last ``new`` tokens differ from cached ones (what a scenario text changing only in its last
    ``new`` tokens would cost)."""
    rng = np.random.default_rng(0)

    def suffixes(n: int, start: int) -> list[tuple[int, ...]]:
        return [tuple(int(t) for t in rng.integers(start, start + 1000, n)) for _ in range(batch)]
    frozen_sequences = type(backbone).frozen_sequences  # not count_new_tokens' wrapper
    seconds = []
    for _ in range(repeats):
        backbone.suffix_cache.clear()
        shared = suffixes(SUFFIX_TOKENS - new, 100)
        frozen_sequences(backbone, [s + t for s, t in zip(shared, suffixes(new, 2000), strict=True)])
        changed = [s + t for s, t in zip(shared, suffixes(new, 3000), strict=True)]
        start = time.perf_counter()
        frozen_sequences(backbone, changed)
        seconds.append(time.perf_counter() - start)
    return 1e3 * float(np.median(seconds)) / batch


def requirement(keep: dict, compiled: dict) -> tuple[list[str], dict]:
    """Report lines (and data) on the decider budget the target leaves, against the matmul floor."""
    backbone = compiled.pop("backbone")
    simulator = 1e3 * compiled["simulator"] / compiled["decisions"]
    others = 1e3 * (keep["wall"] - keep["simulator"]) / keep["decisions"]  # planner + wrapper (+ lane keep)
    budget = TARGET * simulator - others
    decider = 1e3 * (compiled["wall"] - compiled["simulator"]) / compiled["decisions"] - others
    tokens = compiled["new_tokens"] / compiled["decisions"]
    rows = round(compiled["new_tokens"] / compiled["frozen_calls"])
    flops = tokens * frozen_matrix_flops(backbone)
    rates = {rows: matmul_rate(backbone, rows), **{r: matmul_rate(backbone, r) for r in LARGE_ROWS}}
    best = max(rates[r] for r in LARGE_ROWS)
    floor, floor_real = 1e3 * flops / best, 1e3 * flops / rates[rows]
    batch = round(compiled["decisions"] / compiled["frozen_calls"])
    fewer = {new: frozen_pass_ms(backbone, batch, new) for new in NEW_TOKENS}
    lines = [
        "",
        f"What the target asks of the decider (the `--compile` run batched across all tracks): at most "
        f"**{budget:.1f} ms** per decision ({TARGET:.0%} of the simulator's {simulator:.1f} ms, less the "
        f"{others:.1f} ms that planner and wrapper take in the constant-action run); it takes **{decider:.1f} ms**. "
        f"Its frozen layers compute {tokens:.1f} new suffix tokens per decision (the scenario's numbers change "
        f"every step; the rest is reused), {flops / 1e9:.1f} GFLOP of weight-matrix products, which take at least "
        f"**{floor_real:.1f} ms** at the bf16 matmul rate this CPU reached in this run for the run's {rows} rows per "
        f"call ({rates[rows] / 1e12:.2f} TFLOP/s) and **{floor:.1f} ms** at its best for large batches "
        f"({best / 1e12:.2f} TFLOP/s, {'/'.join(map(str, LARGE_ROWS))} rows) — before attention, norms, the "
        f"trainable layer and the prompt.",
        "",
        f"The frozen layers alone, per decision, on batches of {batch} (this run's mean) synthetic "
        f"{SUFFIX_TOKENS}-token suffixes of which only the last n tokens are new (what a scenario text that "
        "changes less would cost): " + ", ".join(f"n = {new}: {ms:.1f} ms" for new, ms in fewer.items()) + ".",
        "",
        f"Meeting the target needs the decider **{decider / budget:.1f}x** faster. Against the floors measured here: "
        f"the matrix products alone take {floor_real / budget:.1f}x the budget at the rate this CPU reaches for the "
        f"run's rows and {floor / budget:.1f}x at its best for large batches; a scenario text whose last "
        f"{min(fewer)} tokens alone change would still cost the frozen layers {fewer[min(fewer)] / budget:.1f}x the "
        "budget.",
    ]
    data = {"budget_ms": budget, "decider_ms": decider, "others_ms": others, "new_tokens_per_decision": tokens,
            "rows_per_call": rows, "gflop_per_decision": flops / 1e9, "matmul_flop_per_s": rates,
            "floor_ms_real_rows": floor_real, "floor_ms_best": floor, "frozen_ms_by_new_tokens": fewer}
    return lines, data


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tracks", type=int, default=16)
    parser.add_argument("--duration", type=float, default=10.0, help="track length [s]")
    args = parser.parse_args()
    tracks = [Track(SCENARIO, i, seed) for i, seed in enumerate(all_seeds()[:args.tracks])]
    ticks = cpu_ticks()
    runs = {"constant lane keep": timed_run("keep", tracks, args.tracks, args.duration)}
    for batch in sorted({1, 4, 8, args.tracks}):
        runs[f"LA-RL, batch {batch}" if batch == 1 else f"LA-RL, batched across {batch} tracks"] = \
            timed_run("larl", tracks, batch, args.duration)
    compiled = f"LA-RL --compile, batched across {args.tracks} tracks"
    runs[compiled] = timed_run("larl", tracks, args.tracks, args.duration, compile=True)
    required, required_data = requirement(runs["constant lane keep"], runs[compiled])
    contention = cpu_contention(ticks)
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
        f"{args.tracks} tracks of `{SCENARIO}` in highway-env, {args.duration:.0f} s each, one process. "
        + contention_sentence(contention),
        "",
        "| decider | decisions/s | simulator [ms/step] | planner [ms/step] | wall [ms/step] | wall over simulator |",
        "|---|---|---|---|---|---|",
        *rows,
        "",
        f"Best ({best.removeprefix('LA-RL').lstrip(', ')}): decider + planner add **{overhead:.0%}** over the "
        f"simulator's own time (target ≤ {TARGET:.0%}: {'met' if overhead <= TARGET else 'not met'}).",
        *required,
    ]
    write_report("bench_eval", lines, {"machine": machine(), "runs": runs, "tracks": args.tracks,
                                       "duration_s": args.duration, "cpu": contention, "requirement": required_data})


if __name__ == "__main__":
    main()
