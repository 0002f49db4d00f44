"""Evaluate a decider on the paper's protocols: ``python -m larl.evaluate --decider larl --protocol three-lane``.

Each track is one seeded episode (seeds from ``eval/protocols.json``, the same for every decider
and simulator). Before it, the spawn oracle (:mod:`larl.oracle`) drives the seed once with maximum
in-lane braking to tell whether the spawn is survivable; a failed track is classified from its
log (:mod:`larl.taxonomy`). Every step is logged (:mod:`larl.metrics`); each finished track is written at
once, atomically, to ``<out>/tracks/<scenario>/<track>.json.gz`` (its metrics and its whole step
log), so an interrupted run resumes and skips finished tracks. ``<out>/config.json`` holds what
determines the outcome (simulator, decider, checkpoint digest, planner, SUMO settings, duration);
a directory made under another configuration is refused and nothing in it is overwritten.

Tracks run in ``--workers`` processes (or as Ray tasks with ``--backend ray``); within a process
``--batch`` tracks of one scenario drive in lock-step so the LLM decides them in one batched call
(SUMO: one track at a time per process, libsumo's limit). ``--video K`` drives track K of the
scenario once more and writes a GIF (or MP4) and a snapshot strip of it (:mod:`larl.render`).
"""

from __future__ import annotations

import argparse
import gzip
import hashlib
import json
import os
import sys
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from queue import Empty

import numpy as np
from tqdm import tqdm

from larl.config import COMPILED_WEIGHTS, PLANNER_VARIANTS, SIMULATORS, get_planner_config, get_scenario
from larl.deciders import DECIDERS, check_decider_checkpoint, decided_rows, decider_info, make_decider
from larl.metrics import METRICS_VERSION, backfill, step_record, summarise_tracks, track_metrics
from larl.oracle import spawn_survivable
from larl.paths import EVAL, RESULTS
from larl.protocols import all_seeds, default_tracks, get_protocol, protocol_names, protocol_of
from larl.sims import simulator_info
from larl.taxonomy import classify
from larl.threads import cores, use_threads
from larl.variants import VariantError, load_variant

RUNS = RESULTS / "runs"


def default_checkpoint(decider: str, scenarios: Iterable[str]) -> Path:
    """The shipped checkpoint of ``decider`` for ``scenarios``: ``eval/checkpoints/<decider>-<protocol>``,
    seed 0 of its training on the protocol that holds them (``make ship-checkpoints``). ValueError when
    they belong to two protocols: each protocol has its own checkpoint."""
    protocols = sorted({protocol_of(scenario) for scenario in scenarios})
    if len(protocols) != 1:
        raise ValueError(f"the tracks belong to the protocols {' and '.join(protocols)}, each with its own "
                         f"{decider} checkpoint: give --protocol (or scenarios of one protocol), or --checkpoint")
    return EVAL / "checkpoints" / f"{decider}-{protocols[0]}" / "checkpoints" / "last.pt"


@dataclass(frozen=True)
class Track:
    scenario: str
    index: int  # track i of its scenario
    seed: int


@dataclass(frozen=True)
class RunSpec:
    """Everything a worker needs to drive tracks (plain data: it travels to processes and Ray)."""

    sim: str
    decider: str
    checkpoint: str | None
    planner: str
    duration: float | None  # [s] override of the scenarios' durations (None: the paper's)
    compile: bool = False  # LA-RL: frozen layers compiled by TorchInductor (larl.policy.backbone)
    offroad_fails: bool = True  # the ego's centre leaving the road fails a track
    variant: str | None = None  # a traffic-variant file (larl.variants); None: the default traffic

    def env(self, scenario: str):
        from larl.env import LARLEnv

        overrides = {} if self.duration is None else {"duration": self.duration}
        return LARLEnv(scenario, simulator=self.sim, planner=self.planner, actions=decider_info(self.decider).actions,
                       variant=self.variant, **overrides)


def run_config(spec: RunSpec, checkpoint: dict | None = None) -> dict:
    """What determines a track's outcome; its hash names the configuration of a run directory.

    For the LA-RL decider, ``checkpoint`` (the loaded file of ``spec.checkpoint``) adds its digest
    and its training reward (the ablation label)."""
    if decider_info(spec.decider).checkpoint != (checkpoint is not None):
        raise ValueError(f"the {spec.decider} decider's run configuration needs a loaded checkpoint exactly when "
                         "the decider takes one")
    training, digest = None, None
    if checkpoint is not None:
        training = {key: checkpoint["config"]["args"][key] for key in ("reward", "planner", "scenario", "sim")}
        digest = hashlib.sha256(Path(spec.checkpoint).read_bytes()).hexdigest()[:16]
    config = {"sim": spec.sim, "decider": spec.decider, "planner_variant": spec.planner,
              "planner": get_planner_config(spec.planner).record(),
              "duration": spec.duration, "metrics_version": METRICS_VERSION, "offroad_fails": spec.offroad_fails,
              "checkpoint_sha256": digest, "checkpoint_training": training,
              "sumo": simulator_info(spec.sim).settings()}  # the key predates other simulators' settings
    if spec.variant is not None:  # the complete variant and what it resolves to in this simulator
        variant = load_variant(spec.variant)
        config["traffic_variant"] = variant.record()
        config["traffic_variant_resolved"] = simulator_info(spec.sim).resolved(variant)
    if spec.compile:  # the compiled kernels (and their weights) round differently from eager bf16: never mixed
        config["compiled_backbone"] = f"{COMPILED_WEIGHTS} weights"
    canonical = json.dumps(config, sort_keys=True)
    labels = {} if checkpoint is None else {"checkpoint_seed": checkpoint["config"]["args"]["seed"]}  # the digest
    # already names the checkpoint: its training seed labels the run (report) and stays out of the hash
    return {**config, **labels, "hash": hashlib.sha256(canonical.encode()).hexdigest()[:16]}


def track_file(out: Path, scenario: str, index: int) -> Path:
    """Where a run directory ``out`` keeps track ``index`` of ``scenario``."""
    return out / "tracks" / scenario / f"{index:03d}.json.gz"


def prepare_out(out: Path, config: dict) -> None:
    """Create ``out`` for ``config``, or check that it already belongs to it (never overwrites)."""
    config_file = out / "config.json"
    if config_file.is_file():
        saved = json.loads(config_file.read_text())
        if saved.get("hash") != config["hash"]:
            ours = json.loads(json.dumps(config))  # as saved: tuples are lists
            changed = sorted(k for k in set(ours) | set(saved) if k != "hash" and saved.get(k) != ours.get(k))
            raise SystemExit(f"{out} holds results of another configuration (differs in: {', '.join(changed)}); "
                             "nothing was overwritten — choose another --out")
        return
    if out.exists() and any(out.iterdir()):
        raise SystemExit(f"{out} is not empty and has no config.json: not a larl evaluation directory")
    out.mkdir(parents=True, exist_ok=True)
    config_file.write_text(json.dumps(config, indent=2) + "\n")


def write_track(out: Path, result: dict) -> None:
    """Write one finished track atomically (a kill never leaves a half-written file)."""
    path = track_file(out, result["scenario"], result["index"])
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with gzip.open(tmp, "wt") as f:
        json.dump(result, f)
    os.replace(tmp, path)


def read_track(path: Path) -> dict | None:
    """A stored track, or None for a missing or unreadable file (it is then run again)."""
    try:
        with gzip.open(path, "rt") as f:
            return json.load(f)
    except (OSError, EOFError, json.JSONDecodeError):
        return None


def read_run(out: Path) -> tuple[dict, list[dict]]:
    """A run directory's config and its finished tracks (without their step logs)."""
    config = json.loads((Path(out) / "config.json").read_text())
    tracks = [t for p in sorted(Path(out).glob("tracks/*/*.json.gz")) if (t := read_track(p)) is not None]
    for t in tracks:
        steps = t.pop("steps", None)
        if steps:  # tracks written before some metrics existed get them here
            backfill(t["metrics"], steps, get_scenario(t["scenario"]).dt)
    return config, tracks


# ---------------------------------------------------------------------------------------- driving
class Driver:
    """One process's envs (reused per scenario) and decider; drives groups of tracks in lock-step."""

    def __init__(self, spec: RunSpec) -> None:
        self.spec = spec
        self.envs: dict[str, list] = {}
        self.decider = None

    def envs_for(self, scenario: str, n: int) -> list:
        """``n`` envs of ``scenario``, kept for later groups (SUMO: other scenarios' are closed)."""
        if simulator_info(self.spec.sim).one_per_process:
            for other in [s for s in self.envs if s != scenario]:
                for env in self.envs.pop(other):
                    env.close()
        envs = self.envs.setdefault(scenario, [])
        while len(envs) < n:
            envs.append(self.spec.env(scenario))
        return envs[:n]

    def drive(self, tracks: list[Track], emit, record: bool = False) -> None:
        """Drive ``tracks`` (one scenario) together; ``emit(result)`` each as soon as it ends.

        With ``record`` the result also holds every state and planned trajectory (for videos).
        """
        envs = self.envs_for(tracks[0].scenario, len(tracks))
        if self.decider is None:
            self.decider = make_decider(self.spec.decider, envs[0].observation_space, envs[0].action_space,
                                        None if self.spec.checkpoint is None else Path(self.spec.checkpoint),
                                        compile=self.spec.compile)
        active = []
        for track, env in zip(tracks, envs, strict=True):
            survivable = spawn_survivable(env.sim, track.seed, env.config.planner)
            obs, _ = env.reset(seed=track.seed)
            active.append({"track": track, "env": env, "obs": obs, "steps": [], "start": env.state,
                           "states": [env.state], "plans": [None], "survivable": survivable})
        while active:
            start = time.perf_counter()
            actions = self.decider.decide(np.stack([a["obs"] for a in active]),
                                          [(a["track"].scenario, a["track"].index) for a in active])
            elapsed = time.perf_counter() - start
            decided = decided_rows(self.decider, len(active))
            per_decision = elapsed / max(int(decided.sum()), 1)
            still = []
            for a, action, row_decided in zip(active, actions, decided, strict=True):
                a["obs"], _, terminated, truncated, info = a["env"].step(int(action))
                a["steps"].append(step_record(info, per_decision if row_decided else 0.0,
                                              a["env"].last_timing["solve"], row_decided))
                if record:
                    a["states"].append(a["env"].state)
                    a["plans"].append(info["plan"])
                if terminated or truncated:
                    emit(self._result(a, record))
                else:
                    still.append(a)
            active = still

    def _result(self, a: dict, record: bool) -> dict:
        track, env, start = a["track"], a["env"], a["start"]
        scenario = env.config.scenario
        metrics = track_metrics(a["steps"], scenario.dt, scenario.steps, start.ego.x, start.lane_of(start.ego.y),
                                self.spec.offroad_fails)
        metrics["spawn_survivable"] = a["survivable"]
        metrics["failure_class"] = classify(a["steps"], a["survivable"], scenario.dt, self.spec.offroad_fails)
        result = {"scenario": track.scenario, "index": track.index, "seed": track.seed, "sim": self.spec.sim,
                  "decider": self.spec.decider, "metrics": metrics,
                  "steps": {key: [s[key] for s in a["steps"]] for key in a["steps"][0]}}
        if record:
            result["states"], result["plans"] = a["states"], a["plans"]
        return result

    def close(self) -> None:
        for envs in self.envs.values():
            for env in envs:
                env.close()
        self.envs = {}


_driver: Driver | None = None  # a worker process's driver, kept across its jobs


def _worker_init(threads: int) -> None:
    use_threads(threads)


def _worker_job(args: tuple[RunSpec, list[Track], object]) -> int:
    global _driver
    spec, tracks, queue = args
    if _driver is None or _driver.spec != spec:
        _driver = Driver(spec)
    _driver.drive(tracks, queue.put)
    return len(tracks)


def _ray_job(spec: RunSpec, tracks: list[Track]) -> list[dict]:
    driver = Driver(spec)
    results: list[dict] = []
    try:
        driver.drive(tracks, results.append)
    finally:
        driver.close()
    return results


def jobs_for(tracks: list[Track], batch: int) -> list[list[Track]]:
    """Groups of at most ``batch`` tracks of the same scenario, in order."""
    groups: list[list[Track]] = []
    for track in tracks:
        if groups and groups[-1][0].scenario == track.scenario and len(groups[-1]) < batch:
            groups[-1].append(track)
        else:
            groups.append([track])
    return groups


def _drive_on_ray(spec: RunSpec, jobs: list[list[Track]], record, ray_address: str | None) -> None:
    import ray

    ray.init(address=ray_address, ignore_reinit_error=True, log_to_driver=False)
    try:
        remote = ray.remote(_ray_job)
        pending = [remote.remote(spec, job) for job in jobs]
        while pending:
            finished, pending = ray.wait(pending, num_returns=1)
            for result in ray.get(finished[0]):
                record(result)
    finally:
        ray.shutdown()  # a local instance stops; a cluster is only disconnected from


def _drive_here(spec: RunSpec, jobs: list[list[Track]], record, threads: int) -> None:
    use_threads(threads)
    driver = Driver(spec)
    try:
        for job in jobs:
            driver.drive(job, record)
    finally:
        driver.close()


def _drive_in_processes(spec: RunSpec, jobs: list[list[Track]], record, workers: int, threads: int) -> None:
    """``workers`` spawned processes, ``threads`` (0: the cores) shared among them; results come back as each
    track ends."""
    import multiprocessing

    context = multiprocessing.get_context("spawn")
    expected = sum(len(job) for job in jobs)
    with context.Manager() as manager, context.Pool(workers, _worker_init,
                                                      (max(1, (threads or cores()) // workers),)) as pool:
        queue = manager.Queue()
        pending = pool.map_async(_worker_job, [(spec, job, queue) for job in jobs], chunksize=1)
        done = 0
        while done < expected:
            if pending.ready() and queue.empty():
                pending.get()  # re-raises a worker's error
                break
            try:
                result = queue.get(timeout=1.0)
            except Empty:
                continue
            record(result)
            done += 1


def run(spec: RunSpec, tracks: list[Track], out: Path, workers: int, batch: int, backend: str = "local",
        ray_address: str | None = None, threads: int = 0) -> None:
    """Drive the tracks not yet in ``out`` and write each as it finishes, with a progress bar; ``threads``
    torch threads in all, shared by the workers (0: here torch's setting as it is, several workers the cores;
    not set for Ray's tasks: Ray's own)."""
    todo = [t for t in tracks if read_track(track_file(out, t.scenario, t.index)) is None]
    print(f"{len(tracks)} tracks, {len(tracks) - len(todo)} already in {out}, running {len(todo)}")
    if not todo:
        return
    batch = 1 if simulator_info(spec.sim).one_per_process else batch
    jobs = jobs_for(todo, batch)
    outcomes: list[bool] = []
    bar = tqdm(total=len(todo), desc=f"{spec.decider} on {spec.sim}", unit="track")

    def record(result: dict) -> None:
        write_track(out, result)
        outcomes.append(result["metrics"]["success"])
        bar.update()
        bar.set_postfix(success=f"{np.mean(outcomes):.0%}")

    if backend == "ray":
        _drive_on_ray(spec, jobs, record, ray_address)
    elif workers == 1:
        _drive_here(spec, jobs, record, threads)
    else:
        _drive_in_processes(spec, jobs, record, workers, threads)
    bar.close()


# ---------------------------------------------------------------------------------------- tables
def summarise(tracks: list[dict]):
    """Per scenario: the Table II quantities over its tracks (:func:`larl.metrics.summarise_tracks`)."""
    import pandas as pd

    return summarise_tracks(pd.DataFrame([{"scenario": t["scenario"], **t["metrics"]} for t in tracks]), ["scenario"])


def summary_markdown(summary) -> list[str]:
    """A run's table: Table II's metrics per scenario (as the report's) and the seconds per decision."""
    import pandas as pd

    from larl.tables import markdown_table, metric_cells

    return markdown_table(pd.DataFrame([{"Scenario": r.scenario, **metric_cells(r),
                                         "Ctr. Eff. [s/decision]": f"{r.control_efficiency:.4f}"}
                                        for r in summary.itertuples()]))


# ---------------------------------------------------------------------------------------- CLI
def write_video(spec: RunSpec, track: Track, out_dir: Path) -> list[Path]:
    """Drive ``track`` under ``spec`` and write its animation and snapshot strip (:mod:`larl.render`) into
    ``out_dir``; returns both paths."""
    from larl.render import write_track_pictures

    results: list[dict] = []
    driver = Driver(spec)
    try:
        driver.drive([track], results.append, record=True)
    finally:
        driver.close()
    (result,) = results
    stem = f"{spec.sim}__{spec.decider}__{track.scenario}__track{track.index:03d}"
    paths = write_track_pictures(result["states"], result["plans"], out_dir, stem)
    print(f"{'success' if result['metrics']['success'] else 'failure'}: {paths[0]}, {paths[1]}")
    return paths


def select_tracks(protocol: str | None, scenarios: list[str] | None, tracks: int | None) -> list[Track]:
    """The tracks of ``--protocol`` or of each ``--scenario`` (first ``tracks`` of each)."""
    if scenarios:
        seeds, selected = all_seeds(), []
        for name in scenarios:
            get_scenario(name)
            count = tracks or default_tracks(name)
            if count > len(seeds):
                raise ValueError(f"at most {len(seeds)} tracks per scenario (eval/protocols.json), got {count}")
            selected += [Track(name, i, seeds[i]) for i in range(count)]
        return selected
    return [Track(s, i, seed) for p in get_protocol(protocol or "all", tracks) for s in p.scenarios
            for i, seed in enumerate(p.seeds)]


def parse_args(argv: list[str] | None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim", default="highway", choices=SIMULATORS)
    parser.add_argument("--decider", default="larl", help=f"one of: {', '.join(DECIDERS)}")
    parser.add_argument("--checkpoint", type=Path, default=None,
                        help="a trained decider's checkpoint (default: the shipped one of the tracks' protocol, "
                             "eval/checkpoints/<decider>-<protocol>)")
    parser.add_argument("--protocol", default=None, help=f"one of: {', '.join(protocol_names())} (default: all)")
    parser.add_argument("--scenario", action="append", help="a scenario instead of a protocol (repeatable)")
    parser.add_argument("--tracks", type=int, default=None, help="only the first N tracks of each scenario")
    parser.add_argument("--planner", default=None,
                        help=f"planner variant: {', '.join(PLANNER_VARIANTS)} (default: the decider's, slack for most)")
    parser.add_argument("--duration", type=float, default=None, help="override the track duration [s]")
    parser.add_argument("--workers", type=int, default=1, help="parallel worker processes")
    parser.add_argument("--threads", type=int, default=0,
                        help="torch threads in all, shared by the workers, at least one each (default 0: torch's "
                             "default, one per core unless OMP_NUM_THREADS says otherwise)")
    parser.add_argument("--batch", type=int, default=4,
                        help="tracks a worker drives together (highway-env); batched LLM calls pay off on a CPU "
                             "with AMX, on AVX2 alone 1 is fastest (eval/results/bench_policy.md)")
    parser.add_argument("--backend", default="local", choices=("local", "ray"))
    parser.add_argument("--ray-address", default=None, help="an existing Ray cluster (default: start a local one)")
    parser.add_argument("--variant", type=Path, default=None,
                        help="a traffic-variant file (TOML, larl.variants; eval/variants/ holds the committed set)")
    parser.add_argument("--out", type=Path, default=None, help="run directory (default eval/results/runs/<...>)")
    parser.add_argument("--compile", action="store_true",
                        help="LA-RL: compile the frozen layers (TorchInductor; minutes of compilation per worker, "
                             "then ~2x faster decisions on CPU)")
    parser.add_argument("--offroad-ok", action="store_true",
                        help="do not fail a track when the ego's centre leaves the road (default: it fails)")
    parser.add_argument("--video", type=int, default=None, metavar="TRACK",
                        help="write a video and snapshot strip of track TRACK of the (single) scenario")
    args = parser.parse_args(argv)
    if args.decider not in DECIDERS:
        parser.error(f"unknown decider {args.decider!r}; known: {', '.join(DECIDERS)}")
    if args.protocol is not None and args.scenario:
        parser.error("give --protocol or --scenario, not both")
    if args.protocol is not None and args.protocol not in protocol_names():
        parser.error(f"unknown protocol {args.protocol!r}; known: {', '.join(protocol_names())}")
    for name, value in (("--tracks", args.tracks), ("--workers", args.workers), ("--batch", args.batch)):
        if value is not None and value < 1:
            parser.error(f"{name} must be >= 1, got {value}")
    if args.threads < 0:
        parser.error(f"--threads must be >= 0 (0: torch's default), got {args.threads}")
    if args.duration is not None and not args.duration > 0:
        parser.error(f"--duration must be positive, got {args.duration}")
    info = decider_info(args.decider)
    args.planner = args.planner or info.planner
    if args.compile and not info.llm:
        parser.error(f"--compile applies to the language-model deciders only, not {args.decider}")
    if args.video is not None and len(args.scenario or []) != 1:
        parser.error("--video needs exactly one --scenario")
    try:
        args.selected = select_tracks(args.protocol, args.scenario, args.tracks)
    except ValueError as error:
        parser.error(str(error))
    if args.video is not None and not 0 <= args.video < len(args.selected):
        parser.error(f"--video {args.video}: {args.scenario[0]} has tracks 0-{len(args.selected) - 1}")
    if args.variant is not None:
        try:
            load_variant(args.variant).check_simulator(args.sim)
        except VariantError as error:
            parser.error(str(error))
    args.loaded_checkpoint = None
    if info.checkpoint:  # before any writing
        args.checkpoint, args.loaded_checkpoint = checked_checkpoint(parser, args.decider, args.checkpoint,
                                                                     {t.scenario for t in args.selected})
    return args


def checked_checkpoint(parser: argparse.ArgumentParser, decider: str, path: Path | None,
                       scenarios: Iterable[str]) -> tuple[Path, dict]:
    """``path`` (default: the shipped checkpoint of ``scenarios``' protocol) and its contents, checked to
    belong to ``decider``: a missing, corrupt or mismatched file is ``parser``'s error (exit 2)."""
    try:
        path = path or default_checkpoint(decider, scenarios)
        return path, check_decider_checkpoint(decider, path)
    except (FileNotFoundError, ValueError) as error:
        parser.error(str(error))


def default_out(spec: RunSpec, protocol: str | None, scenarios: list[str] | None) -> Path:
    """``eval/results/runs/<sim>__<decider>__<protocol or scenarios>[__<variant>…]``; a checkpoint other
    than the protocol's shipped one adds its label."""
    scope = protocol or ("+".join(scenarios) if scenarios else "all")
    own_planner = spec.planner == decider_info(spec.decider).planner
    variant = ("" if own_planner else f"__{spec.planner}") + ("__compiled" if spec.compile else "")
    variant += "" if spec.offroad_fails else "__offroad-ok"
    if spec.variant is not None:
        variant += f"__traffic-{load_variant(spec.variant).name}"
    if spec.checkpoint is not None and not _is_shipped(spec, protocol, scenarios):
        variant += f"__{checkpoint_label(Path(spec.checkpoint))}"
    return RUNS / f"{spec.sim}__{spec.decider}__{scope}{variant}"


def _is_shipped(spec: RunSpec, protocol: str | None, scenarios: list[str] | None) -> bool:
    """Whether ``spec``'s checkpoint is the shipped one of the selected tracks' protocol."""
    names = scenarios or [name for p in get_protocol(protocol or "all") for name in p.scenarios]
    try:
        return Path(spec.checkpoint).resolve() == default_checkpoint(spec.decider, names).resolve()
    except ValueError:  # tracks of two protocols: no single shipped checkpoint
        return False


def checkpoint_label(path: Path) -> str:
    """A run directory's name for a checkpoint other than the default: its training run's
    directory (``<run>/checkpoints/<file>``), else the file's stem."""
    return path.parent.parent.name if path.parent.name == "checkpoints" else path.stem


def main(argv: list[str] | None = None):
    args = parse_args(argv)
    spec = RunSpec(sim=args.sim, decider=args.decider, planner=args.planner, duration=args.duration,
                   checkpoint=str(args.checkpoint) if decider_info(args.decider).checkpoint else None,
                   compile=args.compile, offroad_fails=not args.offroad_ok,
                   variant=None if args.variant is None else str(args.variant))
    tracks = args.selected
    checkpoint = args.loaded_checkpoint
    if args.video is not None:
        return write_video(spec, tracks[args.video], args.out or RUNS / "videos")
    config = run_config(spec, checkpoint)
    out = args.out or default_out(spec, args.protocol, args.scenario)
    prepare_out(out, config)
    run(spec, tracks, out, args.workers, args.batch, args.backend, args.ray_address, args.threads)
    _, finished = read_run(out)
    wanted = {(t.scenario, t.index) for t in tracks}
    summary = summarise([t for t in finished if (t["scenario"], t["index"]) in wanted])
    lines = summary_markdown(summary)
    (out / "summary.md").write_text(f"`python -m larl.evaluate {' '.join(sys.argv[1:] if argv is None else argv)}`"
                                    "\n\n" + "\n".join(lines) + "\n")
    print("\n".join(lines))
    return summary


if __name__ == "__main__":
    main()
