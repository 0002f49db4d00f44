"""Core benchmark (``make bench``): planner solve time, env step split, prompt size, lane-keep safety.

1. Real episode states: ``lane-4-density-2.0`` driven by a random lateral policy (15 % left,
   70 % keep, 15 % right). Every QP the planner meets is recorded, then solved again by DAQP
   (larl's default, built once), qpOASES and OSQP (built once), and by Ipopt with the problem
   rebuilt every step (the baseline). Median and p95 over all of them.
2. The env step time split into simulator and planner, from the same episodes.
3. The prompt's token counts (constant prefix; scenario suffix over the recorded states).
4. Ten 60-s ``lane-3-density-1.0`` episodes with the constant action "lane keep".

Writes ``eval/results/bench_core.{md,json}``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np
from tqdm import tqdm

from larl.benchmarks.common import machine, summary_ms, write_report
from larl.config import PlannerConfig
from larl.env import LARLEnv
from larl.evaluate import RunSpec, Track, prepare_out, read_run, run, run_config
from larl.planner.mpc_dcbf import build_qp, qp_solver


def record_episodes(seeds: list[int]) -> tuple[list, list, dict[str, list[float]]]:
    """Drive random-policy episodes; return (QP arguments, states, per-step timings)."""
    env = LARLEnv("lane-4-density-2.0")
    problems, states, timings = [], [], {"planner": [], "simulator": [], "step": []}
    rng = np.random.default_rng(0)
    for seed in tqdm(seeds, desc="episodes (random lateral policy)"):
        env.reset(seed=seed)
        done = False
        while not done:
            states.append(env.state)
            start = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(int(rng.choice(3, p=[0.15, 0.7, 0.15])))
            timings["step"].append(time.perf_counter() - start)
            problems.append({k: np.array(v) for k, v in env.actions.planner.last_problem.items()})
            timings["planner"].append(env.last_timing["planner"])
            timings["simulator"].append(env.last_timing["simulator"])
            done = terminated or truncated
    env.close()
    return problems, states, timings


def time_solver(solver, problems: list[dict]) -> tuple[list[float], list[np.ndarray]]:
    times, first_inputs = [], []
    for args in problems:
        start = time.perf_counter()
        sol = solver(**args)
        times.append(time.perf_counter() - start)
        first_inputs.append(np.asarray(sol["x"]).ravel()[:2])
    return times, first_inputs


def time_ipopt_rebuilt(config: PlannerConfig, problems: list[dict]) -> tuple[list[float], list[float], list]:
    """Rebuild the symbolic problem and an Ipopt solver every step, then solve."""
    total, solve_only, first_inputs = [], [], []
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
    for args in tqdm(problems, desc="Ipopt, rebuilt each step"):
        start = time.perf_counter()
        solver = ca.nlpsol("ipopt_rebuilt", "ipopt", build_qp(config).problem, opts)
        built = time.perf_counter()
        sol = solver(**{k: v for k, v in args.items() if k != "x0"})
        end = time.perf_counter()
        total.append(end - start)
        solve_only.append(end - built)
        first_inputs.append(np.asarray(sol["x"]).ravel()[:2])
    return total, solve_only, first_inputs


def lane_keep_tracks(seeds: list[int]) -> list[dict]:
    """Metrics of 60-s ``lane-3-density-1.0`` tracks driven by "lane keep" (two processes)."""
    with tempfile.TemporaryDirectory() as out:
        spec = RunSpec(sim="highway", decider="keep", checkpoint=None, planner="slack", duration=None)
        prepare_out(Path(out), run_config(spec))
        run(spec, [Track("lane-3-density-1.0", i, seed) for i, seed in enumerate(seeds)], Path(out), workers=2,
            batch=1)
        _, tracks = read_run(Path(out))
    return [{"seed": t["seed"], **t["metrics"]} for t in sorted(tracks, key=lambda t: t["index"])]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=4, help="random-policy episodes to record (150 steps each)")
    parser.add_argument("--safety-seeds", type=int, default=10, help="60-s lane-keep episodes")
    args = parser.parse_args()

    config = PlannerConfig()
    problems, states, timings = record_episodes(list(range(args.episodes)))
    qp = build_qp(config)
    results: dict[str, dict] = {}
    reference_u = None
    for name in ("daqp", "qpoases", "osqp"):
        solver = qp_solver(qp, PlannerConfig(solver=name))
        solver(**problems[0])
        times, us = time_solver(solver, problems)
        results[name] = summary_ms(times)
        if reference_u is None:
            reference_u = np.array(us)
        results[name]["max_du0_vs_daqp"] = float(np.abs(np.array(us) - reference_u).max())
    total, solve_only, us = time_ipopt_rebuilt(config, problems)
    results["ipopt_rebuilt"] = summary_ms(total)
    results["ipopt_rebuilt"]["solve_only_median_ms"] = summary_ms(solve_only)["median_ms"]
    results["ipopt_rebuilt"]["max_du0_vs_daqp"] = float(np.abs(np.array(us) - reference_u).max())

    from larl.model_files import load_tokenizer
    from larl.prompt import PromptTemplate

    tokenizer = load_tokenizer()
    template = PromptTemplate.from_tokenizer(tokenizer)
    suffix_tokens = [len(tokenizer.encode(template.suffix(s))) for s in states]
    prefix_tokens = len(tokenizer.encode(template.prefix))

    safety = lane_keep_tracks(list(range(args.safety_seeds)))

    daqp, ipopt = results["daqp"], results["ipopt_rebuilt"]
    step = {k: summary_ms(v) for k, v in timings.items()}
    lines = [
        "# Core benchmark (`make bench`)",
        "",
        f"Machine: {machine()}. Command: `make bench` (`python -m larl.benchmarks.core`).",
        "",
        f"## MPC-DCBF solve time over {len(problems)} QPs of real `lane-4-density-2.0` states",
        "",
        "| solver | median [ms] | p95 [ms] | max abs diff of u0 vs DAQP |",
        "|---|---|---|---|",
        *[f"| {name} | {r['median_ms']:.3f} | {r['p95_ms']:.3f} | {r['max_du0_vs_daqp']:.2e} |"
          for name, r in results.items()],
        "",
        f"DAQP (larl's default, built once) vs Ipopt rebuilt each step: "
        f"**{ipopt['median_ms'] / daqp['median_ms']:.0f}x** "
        f"faster (median); Ipopt's solve alone (without the rebuild) takes {ipopt['solve_only_median_ms']:.2f} ms.",
        "",
        "## Env step time (same episodes)",
        "",
        "| part | median [ms] | p95 [ms] |",
        "|---|---|---|",
        *[f"| {k} | {v['median_ms']:.2f} | {v['p95_ms']:.2f} |" for k, v in step.items()],
        "",
        f"Planner share of the step: {step['planner']['median_ms'] / step['step']['median_ms']:.1%} (median).",
        "",
        "## Prompt size (SmolLM2 tokenizer)",
        "",
        f"Constant prefix: {prefix_tokens} tokens. Scenario suffix: median {np.median(suffix_tokens):.0f}, "
        f"max {max(suffix_tokens)} tokens over the recorded states.",
        "",
        f"## Lane keep, 60 s, `lane-3-density-1.0`, seeds 0-{args.safety_seeds - 1}",
        "",
        f"Collisions: {sum(r['collision'] for r in safety)}; unsolvable steps: "
        f"{sum(r['unsolvable_steps'] for r in safety)}; successful episodes: "
        f"{sum(r['success'] for r in safety)}/{len(safety)}; mean progress "
        f"{np.mean([r['progress'] for r in safety]):.0f} m.",
    ]
    write_report("bench_core", lines, {"machine": machine(), "solvers": results, "env_step": step,
                                       "prompt_tokens": {"prefix": prefix_tokens, "suffix": suffix_tokens},
                                       "lane_keep": safety})


if __name__ == "__main__":
    main()
