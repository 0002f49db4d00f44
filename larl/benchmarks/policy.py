"""Policy benchmark (``make bench-policy``): decision latency, throughput, PPO update, memory, load.

All on real observations recorded from ``lane-4-density-2.0`` (lane keep), in one run:

- decision latency, batch 1, observation → action probabilities, for each optimisation step:
  the plain Hugging Face fp32 forward of the whole prompt (baseline), the lean fp32 layers with
  the prefix cache, the same in bf16, bf16 with pre-packed weights, and that with the reuse of
  the suffix tokens consecutive decisions share (larl's default, decisions in episode order);
  the default with its frozen layers compiled (``--compile``: int8 weights; compilation time
  reported), and compiled with bf16 and with int4 weights;
  how far each path's action probabilities are from the fp32 path's (the trained checkpoint);
  where the time of the default and of ``--compile`` goes, and the floor of one pass (the frozen
  layers on one token); the variants take turns on blocks of consecutive observations (each
  decides as in a driving loop, its own weights in the cache) and the CPU time the run did not
  get (steal, other processes) is reported;
- throughput at batch 8;
- one PPO epoch over a 256-sample rollout with memoised frozen activations vs recomputing the
  whole backbone for every minibatch;
- end-to-end training throughput on highway-env and on SUMO, with the shares of the simulator,
  the planner and the model;
- peak resident memory of a short training run, and model load times (conversion, later runs).

Writes ``eval/results/bench_policy.{md,json}`` and the README block.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback

from larl.benchmarks.common import contention_sentence, cpu_contention, cpu_ticks, machine, summary_ms, write_report
from larl.checkpoint import load_checkpoint
from larl.config import ACTION_KEEP
from larl.env import LARLEnv
from larl.evaluate import default_checkpoint
from larl.policy.actor_critic import LLMActorCriticPolicy
from larl.policy.llama import PARAMETERS
from larl.policy.reference import load_model, reference_features
from larl.state import decode

PLAIN = "plain fp32, whole prompt (Hugging Face)"
LEAN_FP32 = "lean fp32, prefix cached"
DEFAULT = "lean bf16, packed weights, prefix cached, suffix reuse (default, consecutive decisions)"
COMPILED = "the same, frozen layers compiled, int8 weights (`--compile`)"
COMPILED_WEIGHTS = {"bf16": "the same, frozen layers compiled, bf16 weights",
                    "int4": "the same, frozen layers compiled, int4 weights"}
BLOCK = 8  # consecutive observations a variant decides in one turn
SCENARIO = "lane-4-density-2.0"  # where the observations are recorded
CHECKPOINT = default_checkpoint("larl", [SCENARIO])  # the trained heads: the shipped checkpoint of its protocol


def record_observations(n: int) -> tuple[LARLEnv, np.ndarray]:
    env = LARLEnv(SCENARIO)
    obs, _ = env.reset(seed=0)
    observations = [obs]
    while len(observations) < n:
        obs, _, terminated, truncated, _ = env.step(ACTION_KEEP)
        observations.append(obs)
        if terminated or truncated:
            obs, _ = env.reset(seed=len(observations))
    return env, np.asarray(observations, dtype=np.float32)


def record_tracks(env: LARLEnv, tracks: int, steps: int) -> np.ndarray:
    """Observations (steps × tracks, obs_dim) of ``tracks`` lane-keep tracks (seeds 100, 101, …)
    stepped in lock-step, ordered step by step: consecutive chunks of ``tracks`` rows are the
    batches an evaluation worker decides together."""
    runs = []
    for track in range(tracks):
        obs, _ = env.reset(seed=100 + track)
        run = [obs]
        while len(run) < steps:
            obs, _, terminated, truncated, _ = env.step(ACTION_KEEP)
            if terminated or truncated:
                obs, _ = env.reset(seed=1000 + 100 * track + len(run))
            run.append(obs)
        runs.append(run)
    return np.asarray([runs[k][t] for t in range(steps) for k in range(tracks)], dtype=np.float32)


def policy_for(env: LARLEnv, dtype: str) -> LLMActorCriticPolicy:
    return LLMActorCriticPolicy(env.observation_space, env.action_space, lambda _: 5e-4, dtype=dtype)


def interleaved_times(variants: dict[str, tuple[Callable, int]], observations: np.ndarray, batch: int = 1,
                      block: int = BLOCK) -> tuple[dict[str, list[float]], dict[str, list[np.ndarray]]]:
    """Wall times and outputs of each variant's ``decide(chunk)`` over consecutive chunks of
    ``observations``, the variants taking turns on blocks of ``block`` chunks (so drifting machine
    load hits all of them alike, while each decides consecutive observations as a driving loop
    does, with its own weights in the CPU's caches); a variant runs on its first ``limit`` chunks."""
    times: dict[str, list[float]] = {name: [] for name in variants}
    outputs: dict[str, list[np.ndarray]] = {name: [] for name in variants}
    starts = range(0, len(observations) - batch + 1, batch)
    for first in range(0, len(starts), block):
        for name, (decide, limit) in variants.items():
            for index in range(first, min(first + block, limit, len(starts))):
                chunk = observations[starts[index]:starts[index] + batch]
                begin = time.perf_counter()
                outputs[name].append(decide(chunk))
                times[name].append(time.perf_counter() - begin)
    return times, outputs


def agreement(outputs: dict[str, list[np.ndarray]], reference: str) -> dict[str, dict[str, float]]:
    """Per variant, how far its action probabilities are from ``reference``'s on the same
    observations: largest and median |Δp| and the share of equal most likely actions."""
    want = np.concatenate(outputs[reference])
    result = {}
    for name, chunks in outputs.items():
        got = np.concatenate(chunks)
        diff = np.abs(got - want[:len(got)])
        result[name] = {"max_abs": float(diff.max()), "median_abs": float(np.median(diff)),
                        "same_argmax": float((got.argmax(1) == want[:len(got)].argmax(1)).mean())}
    return result


def fresh(policy: LLMActorCriticPolicy):
    """Decide every observation from scratch: no memo, no reuse of earlier suffixes."""
    def decide(chunk):
        policy.clear_cache(suffixes=True)
        return policy.action_probabilities(chunk)
    return decide


def driving(policy: LLMActorCriticPolicy):
    """Decide as a driving policy does (``larl.deciders``): no memo, but consecutive decisions
    reuse the frozen layers' results for the suffix tokens they share."""
    def decide(chunk):
        policy.clear_cache()
        return policy.action_probabilities(chunk)
    return decide


def plain_decide(policy: LLMActorCriticPolicy, hf_model):
    """Baseline: the whole prompt through the Hugging Face model in fp32 (its top layers and final
    norm replaced by the policy's trained ones), then the same heads."""
    extractor = policy.features_extractor
    backbone = extractor.backbone
    with torch.no_grad():
        for index, block in enumerate(backbone.trainable, start=backbone.n_frozen):
            layer = hf_model.model.layers[index]
            for name, sources in PARAMETERS.items():
                targets = [layer.get_submodule(source).weight for source in sources]
                for target, part in zip(targets, getattr(block, name).split([t.shape[0] for t in targets]),
                                        strict=True):
                    target.copy_(part)
        hf_model.model.norm.weight.copy_(backbone.final_norm)

    def decide(chunk):
        prompts = [extractor.template.full(decode(row)) for row in chunk]
        features = reference_features(hf_model, extractor.tokenizer, prompts)
        with torch.no_grad():
            latent_pi, _ = policy.mlp_extractor(features)
            return torch.softmax(policy.action_net(latent_pi), -1)
    return decide


def decision_parts(policy: LLMActorCriticPolicy, observations: np.ndarray) -> dict[str, dict[str, float]]:
    """Where a batch-1 decision of the driving path goes: prompt + tokenizer, frozen layers (with
    reuse), trainable top layer, heads; and the frozen layers on a one-token suffix (the floor of
    one pass through them on this machine)."""
    extractor, backbone = policy.features_extractor, policy.features_extractor.backbone
    parts: dict[str, list[float]] = {"prompt + tokenizer": [], "frozen layers": [], "trainable top layer": [],
                                     "heads": [], "frozen layers, 1-token suffix (floor)": []}
    backbone.suffix_cache.clear()
    with torch.no_grad():
        for i in range(len(observations)):
            t0 = time.perf_counter()
            tokens = extractor.suffix_tokens(observations[i:i + 1])
            t1 = time.perf_counter()
            hidden = backbone.frozen_sequences(tokens)[0]
            t2 = time.perf_counter()
            features = backbone.top_forward(hidden[None], torch.tensor([len(hidden) - 1]))
            t3 = time.perf_counter()
            torch.softmax(policy.action_net(policy.mlp_extractor(features)[0]), -1)
            t4 = time.perf_counter()
            backbone.frozen_sequences([tokens[0][:1]])
            t5 = time.perf_counter()
            for name, seconds in zip(parts, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4), strict=True):
                parts[name].append(seconds)
    return {name: summary_ms(times) for name, times in parts.items()}


def reused_share(policy: LLMActorCriticPolicy, observations: np.ndarray) -> float:
    """Median share of suffix tokens that consecutive batch-1 decisions reuse."""
    extractor, backbone = policy.features_extractor, policy.features_extractor.backbone
    backbone.suffix_cache.clear()
    shares = []
    for i in range(len(observations)):
        tokens = extractor.suffix_tokens(observations[i:i + 1])
        backbone.frozen_sequences(tokens)
        shares.append(backbone.reused_tokens / len(tokens[0]))
    return float(np.median(shares[1:]))


def ppo_epoch_seconds(policy: LLMActorCriticPolicy, observations: np.ndarray, memoised: bool) -> float:
    """One PPO-style epoch (forward + backward of evaluate_actions, batch 32) over the samples."""
    obs = torch.as_tensor(observations)
    actions = torch.ones(len(obs), dtype=torch.long)
    policy.clear_cache(suffixes=True)
    with torch.no_grad():
        policy(obs)  # the rollout pass fills the memo
    policy.set_training_mode(True)
    start = time.perf_counter()
    for i in range(0, len(obs), 32):
        if not memoised:
            policy.clear_cache(suffixes=True)
        values, log_prob, _ = policy.evaluate_actions(obs[i:i + 32], actions[i:i + 32])
        loss = -(log_prob.mean()) + 0.5 * values.pow(2).mean()
        policy.optimizer.zero_grad()
        loss.backward()
        policy.optimizer.step()
    policy.set_training_mode(False)
    return time.perf_counter() - start


class _TrainingClock(BaseCallback):
    """Wall time of rollouts during learn()."""

    def __init__(self) -> None:
        super().__init__()
        self.rollout = 0.0
        self._start = 0.0

    def _on_rollout_start(self) -> None:
        self._start = time.perf_counter()

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        self.rollout += time.perf_counter() - self._start


def training_throughput(sim: str, steps: int, dtype: str = "bfloat16", compile: bool = False,
                        n_envs: int = 1) -> dict[str, float]:
    """End-to-end PPO training (``n_envs`` envs, processes when more than one as ``larl.train
    --n-envs`` runs them; the paper's batch and epochs, 128-step rollouts per env; frozen layers in
    ``dtype``, or compiled with ``--compile``'s int8 weights) in env steps per second, and the
    shares of wall time: simulator, planner, model (policy calls during rollouts and the PPO updates),
    the rest (env bookkeeping, reward, SB3). The compilation itself (seconds, ``compile_s``) is not
    in the rate: it is paid once per training process."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from larl.train import build_model
    from larl.train_args import TrainArgs

    with tempfile.TemporaryDirectory() as out:
        args = TrainArgs(sim=sim, timesteps=steps, n_steps=128, out=out, dtype=dtype, n_envs=n_envs)
        vec_env = SubprocVecEnv if n_envs > 1 else DummyVecEnv
        env = vec_env([lambda: Monitor(LARLEnv(args.scenario, simulator=sim))] * n_envs)
        begin = time.perf_counter()
        model = build_model(dataclasses.replace(args, compile=compile), env, Path(out))
        if compile:  # the first decision compiles the graph: leave it out of the rate
            model.policy.predict(env.reset())
            model.policy.clear_cache(suffixes=True)
        compile_s = time.perf_counter() - begin
        clock = _TrainingClock()
        start = time.perf_counter()
        model.learn(total_timesteps=steps, callback=clock)
        total = time.perf_counter() - start
        # each env's simulator and planner seconds (LARLEnv.timing_totals: no step ran outside learn());
        # env processes step side by side, so the busier one's
        totals = env.env_method("get_wrapper_attr", "timing_totals")
        env.close()
    simulator, planner = (max(t[part] for t in totals) for part in ("simulator", "planner"))
    update = total - clock.rollout
    model_time = update + clock.rollout - simulator - planner
    return {"steps_per_s": steps / total, "simulator": simulator / total, "planner": planner / total,
            "model": model_time / total, "ppo_update": update / total, "total_s": total,
            "compile_s": compile_s if compile else 0.0}


def training_peak_rss_mib(steps: int) -> float:
    """Peak resident memory (MiB) of a short ``larl.train`` run: the process's own high-water mark
    (``VmHWM``), which, unlike ``ru_maxrss`` of children, does not inherit the benchmark's own."""
    code = ("import runpy, sys; sys.argv = ['larl.train', *sys.argv[1:]]\n"
            "try:\n    runpy.run_module('larl.train', run_name='__main__')\n"
            "finally:\n    print([l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1])")
    with tempfile.TemporaryDirectory() as out:
        result = subprocess.run([sys.executable, "-c", code, "--timesteps", str(steps), "--n-steps", str(steps // 2),
                                 "--n-epochs", "2", "--out", out], check=True, capture_output=True, text=True)
    return int(result.stdout.split()[-1]) / 1024


def load_seconds() -> tuple[float, float]:
    """Process start to a built policy, in seconds, fresh processes: (first run: an untrained
    policy with the GGUF conversion into an empty cache; later run: the shipped checkpoint
    loaded for evaluation, as ``larl.evaluate`` does)."""
    first = ("import time; t = time.perf_counter(); from larl.env import spaces; "
             "from larl.policy.actor_critic import LLMActorCriticPolicy as P; "
             "P(*spaces(), lambda _: 0.0); print(time.perf_counter() - t)")
    later = ("import time; t = time.perf_counter(); from larl.env import spaces; "
             f"from larl.policy.actor_critic import load_policy; load_policy({str(CHECKPOINT)!r}, *spaces()); "
             "print(time.perf_counter() - t)")

    def run(code: str, **env: str) -> float:
        result = subprocess.run([sys.executable, "-c", code], env={**os.environ, **env}, check=True,
                                capture_output=True, text=True)
        return float(result.stdout.split()[-1])

    with tempfile.TemporaryDirectory() as cache:
        first_s = run(first, LARL_CACHE=cache)
    return first_s, float(np.median([run(later) for _ in range(3)]))


def compiled_policies(env: LARLEnv) -> tuple[LLMActorCriticPolicy, dict[str, LLMActorCriticPolicy], dict]:
    """The default policy with the trained heads, and beside it (same heads): a fresh one, fp32,
    unpacked weights, compiled (int8) and compiled with each of ``COMPILED_WEIGHTS``; plus the
    compilation facts (seconds, what was compiled)."""
    fast = policy_for(env, "bfloat16")
    fast.load_trainable_state_dict(load_checkpoint(CHECKPOINT)["trainable"])  # the trained policy
    policies = {"fast fresh": policy_for(env, "bfloat16"), "fp32": policy_for(env, "float32"),
                "unpacked": policy_for(env, "bfloat16"), "compiled": policy_for(env, "bfloat16"),
                **{weights: policy_for(env, "bfloat16") for weights in COMPILED_WEIGHTS}}
    for policy in policies.values():
        policy.load_trainable_state_dict(fast.trainable_state_dict())
    for block in policies["unpacked"].features_extractor.backbone.frozen:
        block.unpack()
    begin = time.perf_counter()
    compiled_line = policies["compiled"].compile_backbone()
    compile_s = {"compile_backbone": time.perf_counter() - begin}
    weights_lines = {weights: policies[weights].compile_backbone(weights) for weights in COMPILED_WEIGHTS}
    return fast, policies, {"compile_s": compile_s, "compiled_line": compiled_line, "weights_lines": weights_lines}


def measure(n_observations: int) -> dict:
    """Every figure of the report (the JSON's content; :func:`report_lines` renders it)."""
    env, observations = record_observations(n_observations)
    ticks = cpu_ticks()
    hf_model = load_model()
    fast, policies, compilation = compiled_policies(env)
    tracks = record_tracks(env, 8, 8)
    for batch in (1, 8):  # warm-up; the first batch-8 call's time (reported) shows it compiled no new graph
        begin = time.perf_counter()
        fresh(policies["compiled"])(tracks[:batch])
        compilation["compile_s"][f"first batch-{batch} call"] = time.perf_counter() - begin
    for policy in (fast, *policies.values()):
        fresh(policy)(observations[-2:])
        policy.clear_cache(suffixes=True)

    variants = {
        PLAIN: (plain_decide(fast, hf_model), 12),
        LEAN_FP32: (fresh(policies["fp32"]), len(observations)),
        "lean bf16, prefix cached": (fresh(policies["unpacked"]), len(observations)),
        "lean bf16, prefix cached, packed weights": (fresh(policies["fast fresh"]), len(observations)),
        DEFAULT: (driving(fast), len(observations)),
        COMPILED: (driving(policies["compiled"]), len(observations)),
        **{name: (driving(policies[weights]), len(observations)) for weights, name in COMPILED_WEIGHTS.items()},
    }
    times, outputs = interleaved_times(variants, observations)
    latency = {name: summary_ms(t) for name, t in times.items()}
    reused = reused_share(fast, observations)
    parts = {"default": decision_parts(fast, observations),
             "--compile": decision_parts(policies["compiled"], observations)}
    for policy in (fast, *policies.values()):
        policy.clear_cache(suffixes=True)
    batch8 = interleaved_times({"fresh": (fresh(policies["fast fresh"]), 8), "driving": (driving(fast), 8),
                                "compiled": (driving(policies["compiled"]), 8)}, tracks, 8)[0]
    suffix_tokens = [len(tokens) for tokens in fast.features_extractor.suffix_tokens(observations)]
    results = {"machine": machine(), "observations": len(observations), "reused_share": reused,
               "latency": latency, "agreement_vs_fp32": agreement(outputs, LEAN_FP32), "parts": parts,
               "throughput_batch8": {name: 8 / float(np.median(t[1:])) for name, t in batch8.items()},
               **compilation,
               "ppo_epoch_s": {"memoised": ppo_epoch_seconds(fast, observations, memoised=True),
                               "recompute": ppo_epoch_seconds(fast, observations, memoised=False)},
               "peak_rss_mib": training_peak_rss_mib(64),
               "training": {"highway": training_throughput("highway", 256),
                            "sumo": training_throughput("sumo", 256),
                            "highway, fp32 frozen layers": training_throughput("highway", 256, dtype="float32"),
                            "highway, `--compile`": training_throughput("highway", 256, compile=True),
                            "highway, `--compile`, two env processes": training_throughput(
                                "highway", 512, compile=True, n_envs=2)},
               "suffix_tokens": suffix_tokens}
    first_load, later_load = load_seconds()
    results["load_s"] = {"first": first_load, "later": later_load}
    results["cpu"] = cpu_contention(ticks)
    env.close()
    return results


def report_lines(r: dict) -> list[str]:
    """The Markdown report of :func:`measure`'s figures."""
    latency, close, parts, training = r["latency"], r["agreement_vs_fp32"], r["parts"], r["training"]
    compile_s, throughput = r["compile_s"], r["throughput_batch8"]
    memo, recompute = r["ppo_epoch_s"]["memoised"], r["ppo_epoch_s"]["recompute"]
    baseline = latency[PLAIN]["median_ms"]
    default, compiled = latency[DEFAULT]["median_ms"], latency[COMPILED]["median_ms"]
    others = {weights: latency[name]["median_ms"] for weights, name in COMPILED_WEIGHTS.items()}

    def verdict(ms: float) -> str:
        return "met" if ms <= 30 and baseline / ms >= 10 else "not met"

    return [
        "# Policy benchmark (`make bench-policy`)",
        "",
        f"Machine: {r['machine']}. Command: `make bench-policy` (`python -m larl.benchmarks.policy`).",
        f"{r['observations']} observations from `{SCENARIO}`; scenario suffix median "
        f"{np.median(r['suffix_tokens']):.0f} tokens (prefix cached), of which consecutive decisions share a "
        f"median {r['reused_share']:.0%} with the previous one. {contention_sentence(r['cpu'])} Variants take "
        f"turns on blocks of {BLOCK} consecutive observations; the heads are those of {CHECKPOINT.parent.parent.name}.",
        "",
        "## Decision latency, batch 1 (observation → action probabilities)",
        "",
        "| path | median [ms] | p95 [ms] | speed-up vs plain | max \\|Δp\\| vs fp32 | median \\|Δp\\| | same action |",
        "|---|---|---|---|---|---|---|",
        *[f"| {name} | {t['median_ms']:.1f} | {t['p95_ms']:.1f} | {baseline / t['median_ms']:.1f}x | "
          f"{close[name]['max_abs']:.3f} | {close[name]['median_abs']:.4f} | {close[name]['same_argmax']:.0%} |"
          for name, t in latency.items()],
        "",
        "Δp: the action probabilities' difference from the lean fp32 path's (which equals the plain path "
        "within 1e-3, `tests/test_policy.py`) on the same observations (the plain path: its first 12).",
        "",
        f"Default path: **{default:.1f} ms** per decision, **{baseline / default:.1f}x** faster than the plain "
        f"fp32 forward (target ≤ 30 ms and ≥ 10x: {verdict(default)}). With `--compile` ({r['compiled_line']}): "
        f"**{compiled:.1f} ms**, **{baseline / compiled:.1f}x** ({verdict(compiled)}), after compiling for "
        f"{compile_s['compile_backbone']:.0f} s in this process (two graphs, one sample and several: the first "
        f"batch-8 call took {compile_s['first batch-8 call']:.1f} s). Compiled with its frozen weights as bf16: "
        f"{others['bf16']:.1f} ms "
        f"({others['bf16'] / compiled:.2f}x the time of int8); as int4 ({r['weights_lines']['int4']}): "
        f"{others['int4']:.1f} ms ({others['int4'] / compiled:.2f}x).",
        f"Throughput at batch 8 (8 tracks in lock-step, 7 consecutive steps, as an evaluation worker decides "
        f"them): {throughput['driving']:.1f} decisions/s with suffix reuse, {throughput['fresh']:.1f} without, "
        f"{throughput['compiled']:.1f} with suffix reuse and `--compile`.",
        "",
        "Where the time goes (medians, batch 1, consecutive decisions):",
        "",
        "| part | default [ms] | `--compile` [ms] |",
        "|---|---|---|",
        *[f"| {name} | {t['median_ms']:.1f} | {parts['--compile'][name]['median_ms']:.1f} |"
          for name, t in parts["default"].items()],
        "",
        "## PPO update (one epoch over the rollout, minibatch 32)",
        "",
        f"Memoised frozen activations: {memo:.2f} s; recomputing the backbone per minibatch: {recompute:.2f} s "
        f"(**{recompute / memo:.1f}x**).",
        "",
        f"## End-to-end training (`{SCENARIO}`, one env unless stated, 256 steps per env, rollouts of 128, "
        "10 epochs)",
        "",
        "| simulator, frozen layers | env steps/s | vs default | 40,000 steps [h] | simulator | planner | "
        "model (decisions + PPO updates) | of which PPO updates |",
        "|---|---|---|---|---|---|---|---|",
        *[f"| {sim} | {t['steps_per_s']:.1f} | {t['steps_per_s'] / training['highway']['steps_per_s']:.2f}x | "
          f"{40_000 / t['steps_per_s'] / 3600:.1f} | {t['simulator']:.0%} | {t['planner']:.0%} | {t['model']:.0%} | "
          f"{t['ppo_update']:.0%} |" for sim, t in training.items()],
        "",
        f"Default: bf16 frozen layers, eager. `--compile` compiled for "
        f"{training['highway, `--compile`']['compile_s']:.0f} s before its first step (not in its rate).",
        "",
        "## Memory and load time",
        "",
        f"Peak resident memory of a training run: {r['peak_rss_mib']:.0f} MiB. Model load: first run (GGUF "
        f"conversion) {r['load_s']['first']:.1f} s, later runs {r['load_s']['later']:.1f} s (process start to a "
        "built policy).",
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--observations", type=int, default=64)
    args = parser.parse_args()
    results = measure(args.observations)
    write_report("bench_policy", report_lines(results), results)


if __name__ == "__main__":
    main()
