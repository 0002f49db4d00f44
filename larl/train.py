"""Train the LLM actor-critic with PPO: ``python -m larl.train --sim highway --scenario lane-4-density-2.0``.

Defaults are the paper's (Table I, Section V-A). ``--scenario`` takes one scenario, several
(comma-separated) or a protocol name (``three-lane``, ``challenging``): each episode draws one
(:mod:`larl.scenario_mix`). The run directory holds ``checkpoints/last.pt`` (written after every
PPO update: θ_train + heads + optimizer + counters + config), ``progress.csv``
(``progress.csv.N``: segments before each resume) and TensorBoard logs (``train/``, ``rollout/``,
``rewards/<component>``: each reward component's sum per episode, mean of the last 20 episodes, and
``lateral/<move>``: lane changes started, too soon, aborted, per episode likewise), ``training_curve.png``,
``summary.md`` (with the components' shares and the lateral moves) and
``command.txt``. ``--resume`` continues a run from its last checkpoint.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shlex
import sys
import time
from collections import deque
from pathlib import Path

import numpy as np
import pandas as pd
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv
from tqdm import tqdm

from larl.checkpoint import load_checkpoint, save_checkpoint
from larl.config import DECISION_REWARDS, PLANNER_VARIANTS, REWARDS, SIMULATORS
from larl.deciders import decider_info, trained_differently
from larl.decision_period import add_counts, check_dwell
from larl.prompt import PROMPT_VARIANTS
from larl.scenario_mix import parse_scenarios
from larl.tables import markdown_table
from larl.threads import use_threads
from larl.train_args import TrainArgs
from larl.trainers import ALGORITHM_OPTIONS, Trainer, trainer, training_algorithms
from larl.variants import load_variant
from larl.warm_start import RECORD as WARM_START_RECORD
from larl.warm_start import warm_start

CHECKPOINT = Path("checkpoints") / "last.pt"
SAVE_EVERY = 1000  # [steps] at most this far apart between checkpoints (PPO: after every update)
EPISODE_SUMS = ("rewards", "lateral")  # the step infos' dicts summed per episode and logged as <group>/<name>


def parse_args(argv: list[str] | None = None) -> TrainArgs:
    """Command-line arguments; a bad value is one ``error:`` line and exit status 2."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for f in dataclasses.fields(TrainArgs):
        if f.type == "bool":
            parser.add_argument(f"--{f.name.replace('_', '-')}", action="store_true", help=f.metadata["help"])
        else:
            kind = {"int": int, "float": float, "str": str}[f.type]
            parser.add_argument(f"--{f.name.replace('_', '-')}", type=kind, default=f.default, help=f.metadata["help"])
    args = TrainArgs(**vars(parser.parse_args(argv)))
    for name in ("timesteps", "n_envs", "n_steps", "n_epochs", "trainable_layers", "decision_period"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    for name in ("vehicles_count", "duration", "ent_coef", "threads"):
        if getattr(args, name) < 0:
            parser.error(f"--{name.replace('_', '-')} must be >= 0, got {getattr(args, name)}")
    if not 0 < args.gamma <= 1:
        parser.error(f"--gamma must be in (0, 1], got {args.gamma}")
    try:
        apply_method(args)
        method = trainer(args.algo)
        check_dwell(args.dwell)
    except ValueError as error:
        parser.error(str(error))
    defaults = TrainArgs()
    for name in ALGORITHM_OPTIONS:
        if name not in method.options and getattr(args, name) != getattr(defaults, name):
            parser.error(f"--{name.replace('_', '-')} does not apply to {args.algo}")
    args.reward = args.reward or method.reward
    args.decision_reward = args.decision_reward or method.decision_reward
    if method.decision_period is not None:  # the algorithm's own (the RL baselines': highway-env's 1 Hz), recorded
        args.decision_period = method.decision_period
    for name, known in (("sim", SIMULATORS), ("reward", REWARDS), ("planner", PLANNER_VARIANTS),
                        ("prompt", PROMPT_VARIANTS), ("decision_reward", DECISION_REWARDS)):
        if getattr(args, name) not in known:
            parser.error(f"unknown --{name.replace('_', '-')} {getattr(args, name)!r}; known: {', '.join(known)}")
    if args.commit_changes and not args.legal_only:
        parser.error("--commit-changes masks the abort of a change: it needs --legal-only")
    if args.warm_start:
        try:
            demonstrator = decider_info(args.warm_start)
        except ValueError as error:
            parser.error(f"--warm-start: {error}")
        if not demonstrator.planner_only:
            parser.error(f"--warm-start takes a planner-only decider on lateral actions, not {args.warm_start}")
    if args.resume:  # the run to continue: a missing or unreadable checkpoint fails here, before any writing
        if not args.out:
            parser.error("--resume needs --out pointing at the run to continue")
        try:
            saved = load_checkpoint(Path(args.out) / CHECKPOINT)["config"]["args"]
        except (FileNotFoundError, ValueError) as error:
            parser.error(str(error))
        if args.method:  # a run resumes with its own options: one trained otherwise is not this method's
            for option, value in trained_differently(decider_info(args.method), saved).items():
                parser.error(f"{args.out} was trained with {option} = {value}, not as --method {args.method}")
        return args
    try:
        parse_scenarios(args.scenario)
        if args.variant:
            load_variant(args.variant).check_simulator(args.sim)
    except ValueError as error:  # VariantError included
        parser.error(str(error))
    return args


def apply_method(args: TrainArgs) -> None:
    """With ``--method``: its algorithm and the training options that define it (``DeciderInfo.training``)
    set in ``args``; a ``ValueError`` when an option given contradicts them or the method is not trained."""
    if not args.method:
        return
    info, defaults = decider_info(args.method), TrainArgs()
    if info.algo is None:
        raise ValueError(f"the {args.method} decider is not trained: it has no --method to train")
    if args.algo not in (defaults.algo, info.algo):
        raise ValueError(f"--method {args.method} trains with --algo {info.algo}, not {args.algo}")
    args.algo = info.algo
    for option, value in info.training.items():
        given = getattr(args, option)
        if given not in (getattr(defaults, option), value):
            raise ValueError(f"--{option.replace('_', '-')} {given} contradicts --method {args.method}, "
                             f"defined with {option} = {value}")
        setattr(args, option, value)


def make_env(args: TrainArgs):
    return lambda: trainer(args.algo).env(args)


def build_model(args: TrainArgs, env, out: Path):
    """The algorithm's SB3 model on ``env``, logging CSV and TensorBoard to ``out``."""
    model = trainer(args.algo).model(args, env)
    model.set_logger(configure(str(out), ["csv", "tensorboard"]))
    return model


class TrainCallback(BaseCallback):
    """Progress bar with running success rate and reward, a checkpoint after every update, the
    success rate in the logger, and the training curve."""

    def __init__(self, args: TrainArgs, out: Path, total: int) -> None:
        super().__init__()
        self.args, self.out, self.total = args, out, total
        self.trainer: Trainer = trainer(args.algo)
        self.outcomes: deque[bool] = deque(maxlen=20)
        self.returns: deque[float] = deque(maxlen=20)
        # per finished episode: each reward component's sum (rewards/<name>) and lateral moves (lateral/<name>)
        self.episode_sums: deque[dict[str, float]] = deque(maxlen=20)
        self._episode_sums: list[dict[str, float]] = []
        self.bar: tqdm | None = None
        self._unsolvable: np.ndarray | None = None
        self._started = False
        self._saved_at = 0

    def _on_training_start(self) -> None:
        # smoothing=0: the rate (and ETA) averaged over the whole run, rollouts and updates alike,
        # not swinging between a rollout's pace and an update's pause
        self.bar = tqdm(total=self.total, initial=self.model.num_timesteps, unit="step", desc=self.args.algo,
                        dynamic_ncols=True, smoothing=0)
        self._unsolvable = np.zeros(self.training_env.num_envs, dtype=bool)
        self._episode_sums = [{} for _ in range(self.training_env.num_envs)]

    def _on_rollout_start(self) -> None:
        # runs after the previous update: the weights on disk match num_timesteps (DQN updates every
        # step: it saves every SAVE_EVERY steps)
        due = self.trainer.save_every_update or self.model.num_timesteps - self._saved_at >= SAVE_EVERY
        if self._started and due:
            self.save()
        self._started = True
        self.trainer.on_rollout_start(self.model.policy)

    def _on_step(self) -> bool:
        for i, (info, done) in enumerate(zip(self.locals["infos"], self.locals["dones"], strict=True)):
            self._unsolvable[i] |= bool(info.get("unsolvable", False))
            for group in EPISODE_SUMS:
                add_counts(self._episode_sums[i], {f"{group}/{name}": value
                                                   for name, value in info.get(group, {}).items()})
            if done:
                self.episode_sums.append(self._episode_sums[i])
                self._episode_sums[i] = {}
                self.outcomes.append(not info.get("collision", False) and not self._unsolvable[i])
                if "episode" in info:
                    self.returns.append(float(info["episode"]["r"]))
                self._unsolvable[i] = False
        self.bar.update(self.training_env.num_envs)
        if self.outcomes:
            self.bar.set_postfix(success=f"{np.mean(self.outcomes):.0%}",
                                 ep_reward=f"{np.mean(self.returns) if self.returns else float('nan'):.2f}",
                                 episodes=len(self.outcomes))
        return True

    def _on_rollout_end(self) -> None:
        if self.outcomes:
            self.logger.record("rollout/success_rate", float(np.mean(self.outcomes)))
        for key in sorted({key for sums in self.episode_sums for key in sums}):
            self.logger.record(key, float(np.mean([sums.get(key, 0.0) for sums in self.episode_sums])))

    def _on_training_end(self) -> None:
        self.save()
        self.bar.close()

    def save(self) -> None:
        policy = self.model.policy
        save_checkpoint(self.out / CHECKPOINT, trainable=self.trainer.state_dict(policy),
                        optimizer=policy.optimizer.state_dict(), num_timesteps=self.model.num_timesteps,
                        config={"args": dataclasses.asdict(self.args), "method": self.args.algo,
                                "policy_kwargs": self.trainer.policy_kwargs(self.args),
                                **({"traffic_variant": load_variant(self.args.variant).record()}
                                   if self.args.variant else {})},
                        observation_dim=int(np.prod(policy.observation_space.shape)))
        self._saved_at = self.model.num_timesteps
        plot_training_curve(self.out)
        write_summary(self.out, self.model.num_timesteps, self.args.decision_period)


def read_progress(out: Path):
    """All of a run's ``progress.csv`` rows, earlier segments (before each resume) first."""
    segments = sorted(out.glob("progress.csv.*"), key=lambda p: int(p.suffix[1:])) + [out / "progress.csv"]
    frames = [pd.read_csv(p) for p in segments if p.is_file() and p.stat().st_size > 0]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _keep_progress_segment(out: Path) -> None:
    """SB3's CSV logger truncates progress.csv; on resume keep the old rows as the next segment."""
    current = out / "progress.csv"
    if current.is_file():
        current.rename(out / f"progress.csv.{len(list(out.glob('progress.csv.*')))}")


def plot_training_curve(out: Path) -> Path | None:
    """``training_curve.png``: mean episode reward and success rate per PPO update."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = read_progress(out)
    if "time/total_timesteps" not in data:
        return None
    fig, (ax_r, ax_s) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    steps = data["time/total_timesteps"]
    if "rollout/ep_rew_mean" in data:
        ax_r.plot(steps, data["rollout/ep_rew_mean"], marker=".")
    ax_r.set_ylabel("mean episode reward")
    if "rollout/success_rate" in data:
        ax_s.plot(steps, 100 * data["rollout/success_rate"], marker=".", color="tab:green")
    ax_s.set_ylabel("success rate [%]\n(last 20 episodes)")
    ax_s.set_xlabel("environment steps")
    fig.suptitle(f"training: {out.name}")
    fig.tight_layout()
    path = out / "training_curve.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def budget(num_timesteps: int, period: int) -> str:
    """The training budget in words: control steps (0.2 s each), or decisions of ``period`` of them."""
    if period == 1:
        return f"**{num_timesteps}** control steps"
    return f"**{num_timesteps}** decisions of {period} control steps ({num_timesteps * period} control steps)"


def write_summary(out: Path, num_timesteps: int, decision_period: int) -> Path:
    """``summary.md``: the budget reached so far (``num_timesteps`` decisions of ``decision_period`` control
    steps) and the last logged reward and success rate."""
    data = read_progress(out)
    last = data.iloc[-1] if len(data) else {}

    def value(key: str) -> str:
        return f"{last[key]:.3f}" if key in last and last[key] == last[key] else "n/a"

    commands = (out / "command.txt").read_text().strip().splitlines() if (out / "command.txt").is_file() else []
    lines = [f"# Training run `{out.name}`", "",
             f"- environment steps trained: {budget(num_timesteps, decision_period)} "
             "(the paper trains LA-RL 40,000 control steps)",
             f"- updates logged (progress.csv rows): {len(data)}",
             f"- last mean episode reward (SB3 `rollout/ep_rew_mean`): {value('rollout/ep_rew_mean')}",
             f"- last success rate over 20 training episodes: {value('rollout/success_rate')}",
             *lateral_lines(last), *warm_start_lines(out), "", *component_shares(last),
             "Commands that produced it (in order):", "", "```", *commands, "```", "",
             "![training curve](training_curve.png)", ""]
    path = out / "summary.md"
    path.write_text("\n".join(lines))
    return path


def lateral_lines(row) -> list[str]:
    """A summary line on the lateral moves per episode (``lateral/<move>``, last 20 episodes); none before
    they were logged."""
    if "lateral/started" not in row or row["lateral/started"] != row["lateral/started"]:
        return []
    started, too_soon, aborted, by_planner = (float(row.get(f"lateral/{move}", 0.0)) for move in
                                              ("started", "too_soon", "aborted", "planner_aborted"))
    return [f"- lateral moves per episode (last 20 training episodes): {started:.1f} lane changes started, "
            f"{too_soon:.1f} of them too soon after the previous move (−r_exp), {aborted:.1f} aborted "
            f"({by_planner:.1f} by the planner)"]


def warm_start_lines(out: Path) -> list[str]:
    """A summary line on the run's warm start (``warm_start.json``, :mod:`larl.warm_start`); none without one."""
    path = out / WARM_START_RECORD
    if not path.is_file():
        return []
    record = json.loads(path.read_text())
    agreement = ", ".join(f"{name} {100 * share:.0f} %" for name, share in record["agreement_held_out"].items()
                          if share == share)
    counts = ", ".join(f"{n} {name}" for name, n in record["decisions"].items())
    return [f"- warm start before PPO: imitated the {record['demonstrator']} decider on {record['episodes']} episodes "
            f"({counts} decisions); the greedy policy agrees with it on held-out episodes' decisions: {agreement} "
            f"(`{WARM_START_RECORD}`)"]


def component_shares(row) -> list[str]:
    """Markdown lines: each reward component's mean per-episode sum (last 20 episodes, before δ_scal)
    and its share of the sum of their magnitudes; no lines when the row logs none."""
    sums = {key.split("/", 1)[1]: float(row[key]) for key in getattr(row, "index", row)
            if key.startswith("rewards/") and row[key] == row[key]}
    total = sum(abs(v) for v in sums.values())
    if not total:
        return []
    table = pd.DataFrame({"component": list(sums), "sum per episode": [f"{v:.3f}" for v in sums.values()],
                          "share": [f"{abs(v) / total:.0%}" for v in sums.values()]})
    return ["Reward components, sum per episode (mean of the last 20 episodes, before δ_scal), and each one's "
            "share of their magnitudes:", "", *markdown_table(table), ""]


def resolve_run(args: TrainArgs) -> tuple[TrainArgs, Path, dict | None]:
    """The run directory and, with --resume, the saved args and checkpoint."""
    if args.resume:
        out = Path(args.out)
        checkpoint = load_checkpoint(out / CHECKPOINT)
        # a run from before --decision-reward summed its decisions' control steps
        saved = TrainArgs(**{"decision_reward": "sum", **checkpoint["config"]["args"]})
        return (dataclasses.replace(saved, timesteps=args.timesteps, resume=True, out=str(out), compile=args.compile,
                                    threads=args.threads), out, checkpoint)
    name = args.scenario.replace(",", "+")
    method = args.method or training_algorithms()[args.algo]
    out = Path(args.out or f"runs/{name}__{method}__{args.seed}__{time.strftime('%Y%m%d-%H%M%S')}")
    if (out / CHECKPOINT).exists():
        raise SystemExit(f"{out} already holds a run; pass --resume to continue it or choose another --out")
    return args, out, None


def train(args: TrainArgs) -> Path:
    args, out, checkpoint = resolve_run(args)
    use_threads(args.threads)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "command.txt", "a") as f:
        f.write("python -m larl.train " + " ".join(shlex.quote(a) for a in sys.argv[1:]) + "\n")
    (out / "args.json").write_text(json.dumps(dataclasses.asdict(args), indent=2) + "\n")
    if checkpoint is not None and int(checkpoint["num_timesteps"]) >= args.timesteps:
        print(f"{out} has trained {checkpoint['num_timesteps']} of {args.timesteps} steps: nothing left to train")
        plot_training_curve(out)  # refreshed, with no model or simulator built
        write_summary(out, int(checkpoint["num_timesteps"]), args.decision_period)
        return out / CHECKPOINT
    if checkpoint is not None:
        _keep_progress_segment(out)
    vec_cls = SubprocVecEnv if args.n_envs > 1 else DummyVecEnv
    env = vec_cls([make_env(args) for _ in range(args.n_envs)])
    model = build_model(args, env, out)
    if checkpoint is not None:  # a baseline's replay buffer is not kept: DQN resumes with an empty one
        trainer(args.algo).load_state_dict(model.policy, checkpoint["trainable"])
        if checkpoint["optimizer"] is not None:  # a shipped checkpoint (larl.ship) resumes with fresh Adam moments
            model.policy.optimizer.load_state_dict(checkpoint["optimizer"])
        model.num_timesteps = int(checkpoint["num_timesteps"])
        print(f"resuming {out} at {model.num_timesteps} steps")
    callback = TrainCallback(args, out, args.timesteps)
    if checkpoint is None and args.warm_start:  # before PPO, once: a resumed run has it in its checkpoint
        record = warm_start(model.policy, args, out)
        print(f"warm start from {args.warm_start}: {record['minutes']} min, held-out agreement "
              f"{record['agreement_held_out']}")
        callback.init_callback(model)
        callback.save()
    model.learn(total_timesteps=args.timesteps - model.num_timesteps, callback=callback,
                reset_num_timesteps=checkpoint is None)
    env.close()
    return out / CHECKPOINT


def main(argv: list[str] | None = None) -> None:
    print(f"checkpoint: {train(parse_args(argv))}")


if __name__ == "__main__":
    main()
