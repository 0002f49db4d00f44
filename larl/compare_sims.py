"""Evaluate deciders on the paper's protocols in one or both simulators and tabulate them.

``python -m larl.compare_sims --sims sumo`` (``make eval-sumo``): per scenario and decider, the
success rate with its 95 % Wilson interval, collisions and average speed in SUMO.
``python -m larl.compare_sims --sims highway sumo`` (``make eval-cross``): the same tracks (same
seeds, hence the same initial traffic) in both simulators, with the success-rate difference.

Every finished track is appended at once to ``<store>/tracks.jsonl`` (default
``eval/results/tracks``), keyed by (simulator, decider, scenario, seed): a stopped run resumes
and skips what is done, and both tables read the same store. The store's ``config.json``
records what determines a track's outcome (planner variant, checkpoint digest, SUMO settings);
a store made under another configuration is refused, never mixed. Tracks run in ``--workers``
processes (libsumo allows one simulation per process).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import shlex
import sys
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from larl.benchmarks.common import README, RESULTS, write_report
from larl.config import SIMULATORS, SumoConfig, get_planner_config
from larl.evaluate import DECIDERS, DEFAULT_CHECKPOINT, make_decider, run_track
from larl.protocols import get_protocol, protocol_names
from larl.stats import wilson_interval

KEY = ("sim", "decider", "scenario", "seed")
_worker: dict = {"env_key": None, "env": None, "deciders": {}}


def file_digest(path: Path) -> str:
    if not Path(path).is_file():
        raise FileNotFoundError(f"no checkpoint at {path}")
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def store_config(planner: str, checkpoint: Path, deciders: Iterable[str]) -> dict:
    return {"planner": dataclasses.asdict(get_planner_config(planner)),
            "checkpoint_sha256": file_digest(checkpoint) if "larl" in deciders else None,
            "sumo": dataclasses.asdict(SumoConfig())}


def open_store(store: Path, config: dict) -> dict[tuple, dict]:
    """The finished tracks in ``store`` (created if new); refuses another configuration's store."""
    store.mkdir(parents=True, exist_ok=True)
    config_file, tracks_file = store / "config.json", store / "tracks.jsonl"
    if config_file.is_file():
        saved = json.loads(config_file.read_text())
        wanted = json.loads(json.dumps(config))
        if saved.get("checkpoint_sha256") is None:  # a store without LA-RL tracks accepts a checkpoint
            saved["checkpoint_sha256"] = wanted["checkpoint_sha256"]
        if saved != wanted:
            changed = sorted(k for k in wanted if saved.get(k) != wanted[k])
            raise SystemExit(f"{store} holds tracks of another configuration (differs in: {', '.join(changed)}); "
                             "pass another --store")
    config_file.write_text(json.dumps(config, indent=2) + "\n")
    done = {}
    if tracks_file.is_file():
        for line in tracks_file.read_text().splitlines():
            if line.strip():  # a torn last line (killed mid-write) is simply rerun
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    continue
                done[tuple(row[k] for k in KEY)] = row
    return done


def _run_task(task: tuple[str, str, str, int, str, str]) -> dict:
    """Run one track in this process, reusing its env (one per simulator and scenario) and deciders."""
    from larl.env import LARLEnv

    sim, decider, scenario, seed, planner, checkpoint = task
    if _worker["env_key"] != (sim, scenario, planner):
        _close_worker_env()  # libsumo: one simulation per process
        _worker["env"] = LARLEnv(scenario, simulator=sim, planner=planner)
        _worker["env_key"] = (sim, scenario, planner)
    env = _worker["env"]
    if decider not in _worker["deciders"]:
        _worker["deciders"][decider] = make_decider(decider, env, Path(checkpoint))
    row = run_track(env, _worker["deciders"][decider], seed)
    return {"sim": sim, "decider": decider, "scenario": scenario, **row}


def _close_worker_env() -> None:
    if _worker["env"] is not None:
        _worker["env"].close()
    _worker["env"], _worker["env_key"] = None, None


def _init_worker() -> None:
    import torch

    torch.set_num_threads(1)


def run(tasks: list[tuple], workers: int, tracks_file: Path) -> None:
    """Run ``tasks`` and append each finished track to ``tracks_file`` at once."""
    if not tasks:
        return
    outcomes: list[bool] = []
    bar = tqdm(total=len(tasks), desc="tracks", unit="track")
    with tracks_file.open("a") as sink:
        def record(row: dict) -> None:
            sink.write(json.dumps(row) + "\n")
            sink.flush()
            outcomes.append(row["success"])
            bar.update()
            bar.set_postfix(success=f"{np.mean(outcomes):.0%}", last=f"{row['sim']}/{row['decider']}")

        if workers == 1:
            try:
                for task in tasks:
                    record(_run_task(task))
            finally:
                _close_worker_env()
        else:
            import multiprocessing

            with multiprocessing.get_context("spawn").Pool(workers, initializer=_init_worker) as pool:
                for row in pool.imap_unordered(_run_task, tasks):
                    record(row)
    bar.close()


def summarise(rows: pd.DataFrame) -> pd.DataFrame:
    """Per (scenario, decider, sim): tracks, success rate and its 95 % CI, collisions, speed, progress."""
    out = []
    for (scenario, decider, sim), group in rows.groupby(["scenario", "decider", "sim"], sort=False):
        n, wins = len(group), int(group["success"].sum())
        low, high = wilson_interval(wins, n)
        out.append({"scenario": scenario, "decider": decider, "sim": sim, "tracks": n, "success_rate": wins / n,
                    "ci_low": low, "ci_high": high, "collisions": int(group["collision"].sum()),
                    "unsolvable_tracks": int((group["unsolvable_steps"] > 0).sum()),
                    "avg_speed": float(group["avg_speed"].mean()), "avg_progress_m": float(group["progress_m"].mean())})
    return pd.DataFrame(out)


def _rate(row) -> str:
    return f"{row.success_rate:.0%} [{row.ci_low:.0%}, {row.ci_high:.0%}]"


def single_sim_table(summary: pd.DataFrame) -> list[str]:
    lines = ["| scenario | decider | simulator | tracks | success rate [95% CI] | collisions | unsolvable tracks | "
             "avg speed [m/s] | avg progress [m] |", "|---|---|---|---|---|---|---|---|---|"]
    for row in summary.itertuples():
        lines.append(f"| {row.scenario} | {row.decider} | {row.sim} | {row.tracks} | {_rate(row)} | {row.collisions} "
                     f"| {row.unsolvable_tracks} | {row.avg_speed:.1f} | {row.avg_progress_m:.0f} |")
    return lines


def cross_table(summary: pd.DataFrame, sims: list[str]) -> list[str]:
    a, b = sims
    lines = [f"| scenario | decider | tracks | success {a} [95% CI] | success {b} [95% CI] | {b} − {a} | "
             f"avg speed {a} / {b} [m/s] |", "|---|---|---|---|---|---|---|"]
    for (scenario, decider), group in summary.groupby(["scenario", "decider"], sort=False):
        by_sim = {row.sim: row for row in group.itertuples()}
        if not all(s in by_sim for s in sims):
            continue
        ra, rb = by_sim[a], by_sim[b]
        lines.append(f"| {scenario} | {decider} | {ra.tracks} | {_rate(ra)} | {_rate(rb)} | "
                     f"{(rb.success_rate - ra.success_rate) * 100:+.0f} pp | {ra.avg_speed:.1f} / {rb.avg_speed:.1f} |")
    return lines


def main(argv: list[str] | None = None) -> pd.DataFrame:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sims", nargs="+", default=["sumo"], choices=SIMULATORS)
    parser.add_argument("--deciders", nargs="+", default=list(DECIDERS), choices=DECIDERS)
    parser.add_argument("--protocol", default="all", help=f"one of: {', '.join(protocol_names())}")
    parser.add_argument("--tracks", type=int, default=None, help="only the first N tracks of each scenario")
    parser.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT)
    parser.add_argument("--planner", default="slack")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--store", type=Path, default=RESULTS / "tracks")
    parser.add_argument("--name", default=None, help="table name under eval/results/ (default: by --sims)")
    parser.add_argument("--results", type=Path, default=RESULTS, help="where the tables go")
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    if len(set(args.sims)) != len(args.sims):
        parser.error("--sims lists a simulator twice")
    try:
        protocols = get_protocol(args.protocol, args.tracks)
    except ValueError as error:
        parser.error(str(error))
    done = open_store(args.store, store_config(args.planner, args.checkpoint, args.deciders))
    wanted = [(sim, decider, scenario, seed) for sim in args.sims for decider in args.deciders
              for protocol in protocols for scenario in protocol.scenarios for seed in protocol.seeds]
    todo = [(*key, args.planner, str(args.checkpoint)) for key in wanted if key not in done]
    print(f"{len(wanted)} tracks, {len(wanted) - len(todo)} already in {args.store}, running {len(todo)}")
    run(todo, args.workers, args.store / "tracks.jsonl")

    done = open_store(args.store, store_config(args.planner, args.checkpoint, args.deciders))
    rows = pd.DataFrame([done[key] for key in wanted])
    summary = summarise(rows)
    name = args.name or ("eval_sumo" if args.sims == ["sumo"] else "eval_" + "_".join(args.sims))
    command = "python -m larl.compare_sims " + shlex.join(sys.argv[1:] if argv is None else argv)
    scope = ", ".join(f"{p.name} ({len(p.scenarios)} scenarios x {p.tracks} tracks)" for p in protocols)
    lines = [f"# {' vs '.join(args.sims)}: {', '.join(args.deciders)}", "",
             f"Command: `{command}`. Protocol: {scope}; seeds from `eval/protocols.json` (paired across deciders "
             f"and simulators). Success = no collision and no unsolvable planner step for the whole track; "
             "95% Wilson intervals.", ""]
    lines += cross_table(summary, args.sims) if len(args.sims) == 2 else single_sim_table(summary)
    readme = README if args.results.resolve() == RESULTS.resolve() else None
    write_report(name, lines, {"command": command, "summary": summary.to_dict(orient="records")}, args.results, readme)
    summary.to_csv(args.results / f"{name}.csv", index=False)
    return summary


if __name__ == "__main__":
    main()
