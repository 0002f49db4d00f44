"""Drive evaluation tracks with a decider: ``python -m larl.evaluate --decider larl --scenario lane-4-density-2.0``.

A minimal runner (the full evaluation harness with the paper's metrics, protocols and tables
is its own milestone): each track is one seeded episode; it prints, per track, success (no
collision and no unsolvable step), steps, progress and average speed, then the success rate.

Deciders: ``larl`` (the LLM actor-critic from ``--checkpoint``, default: the committed one,
greedy actions) and ``keep`` (constant lane keep).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from tqdm import tqdm

from larl.config import ACTION_KEEP
from larl.env import LARLEnv

DEFAULT_CHECKPOINT = Path(__file__).resolve().parents[1] / "eval" / "checkpoints" / "larl-lane-4-density-2.0" \
    / "checkpoints" / "last.pt"
DECIDERS = ("larl", "keep")


def make_decider(name: str, env: LARLEnv, checkpoint: Path):
    """A function observation → action for the named decider."""
    if name == "keep":
        return lambda obs: ACTION_KEEP
    if name == "larl":
        from larl.policy.actor_critic import load_policy

        policy = load_policy(checkpoint, env.observation_space, env.action_space)

        def decide(obs: np.ndarray) -> int:
            policy.clear_cache()
            return int(np.argmax(policy.action_probabilities(obs[None])[0]))
        return decide
    raise ValueError(f"unknown decider {name!r}; known: {', '.join(DECIDERS)}")


def run_track(env: LARLEnv, decide, seed: int) -> dict:
    obs, _ = env.reset(seed=seed)
    steps = unsolvable = 0
    speeds, start_x = [], env.state.ego.x
    collision = False
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(decide(obs))
        steps += 1
        unsolvable += info["unsolvable"]
        speeds.append(info["speed"])
        collision = collision or info["collision"]
        done = terminated or truncated
    return {"seed": seed, "success": not collision and unsolvable == 0, "collision": collision,
            "unsolvable_steps": unsolvable, "steps": steps, "progress_m": env.state.ego.x - start_x,
            "avg_speed": float(np.mean(speeds))}


def main(argv: list[str] | None = None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decider", default="larl", choices=DECIDERS)
    parser.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT)
    parser.add_argument("--scenario", default="lane-4-density-2.0")
    parser.add_argument("--sim", default="highway")
    parser.add_argument("--planner", default="slack")
    parser.add_argument("--tracks", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first track; track i uses seed + i")
    args = parser.parse_args(argv)
    if args.tracks < 1:
        parser.error(f"--tracks must be >= 1, got {args.tracks}")
    env = LARLEnv(args.scenario, simulator=args.sim, planner=args.planner)
    decide = make_decider(args.decider, env, args.checkpoint)
    results = []
    bar = tqdm(range(args.seed, args.seed + args.tracks), desc=f"{args.decider} on {args.scenario}")
    for seed in bar:
        results.append(run_track(env, decide, seed))
        bar.set_postfix(success=f"{np.mean([r['success'] for r in results]):.0%}")
    env.close()
    for r in results:
        print(f"seed {r['seed']}: {'success' if r['success'] else 'failure'}, {r['steps']} steps, "
              f"progress {r['progress_m']:.0f} m, avg speed {r['avg_speed']:.1f} m/s, "
              f"collision {r['collision']}, unsolvable steps {r['unsolvable_steps']}")
    print(f"success rate: {np.mean([r['success'] for r in results]):.1%} over {len(results)} tracks")
    return results


if __name__ == "__main__":
    main()
