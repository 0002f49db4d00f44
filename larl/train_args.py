"""The arguments of ``python -m larl.train`` (:class:`TrainArgs`): one dataclass, its fields the CLI's options.

Its own module so that what reads a run's saved ``args.json``/checkpoint args (``larl.deciders``,
``larl.trainers``) imports it without importing the training loop.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from larl.config import DECISION_REWARDS, PLANNER_VARIANTS, REWARDS, SIMULATORS, PPOConfig
from larl.prompt import PROMPT_VARIANTS


@dataclass
class TrainArgs:
    algo: str = field(default="ppo-llm", metadata={
        "help": "training algorithm: ppo-llm (LA-RL) or an RL baseline on meta-actions (larl.trainers)"})
    method: str = field(default="", metadata={
        "help": "a registered method (larl.deciders) whose defining training options apply, e.g. larl-plus "
                "(ppo-llm with γ = LONG_HORIZON_GAMMA); default: --algo's own, with the options given"})
    sim: str = field(default="highway", metadata={"help": f"simulator: {', '.join(SIMULATORS)}"})
    scenario: str = field(default="lane-4-density-2.0", metadata={
        "help": "scenario, comma-separated scenarios or a protocol (three-lane, challenging); one is drawn per "
                "episode"})
    timesteps: int = field(default=40_000, metadata={"help": "total environment steps (paper: 40,000)"})
    out: str = field(default="", metadata={"help": "run directory (default runs/<scenario>__larl__<seed>__<time>)"})
    seed: int = field(default=0, metadata={"help": "seed of torch, numpy and the environments"})
    reward: str = field(default="", metadata={
        "help": f"reward: {', '.join(REWARDS)} (default: the algorithm's: larl for ppo-llm, where simple is the "
                "ablation; simple, highway-env's, for the baselines as in highway-env's scripts)"})
    variant: str = field(default="", metadata={"help": "a traffic-variant file (TOML, larl.variants)"})
    planner: str = field(default="slack", metadata={"help": f"planner variant: {', '.join(PLANNER_VARIANTS)}"})
    n_envs: int = field(default=1, metadata={"help": "parallel environment processes"})
    vehicles_count: int = field(default=0, metadata={"help": "background vehicles (0 = the scenario's)"})
    duration: int = field(default=0, metadata={"help": "episode length [s] (0 = the scenario's)"})
    model: str = field(default="", metadata={"help": "local model directory (default: bundled SmolLM2)"})
    trainable_layers: int = field(default=1, metadata={"help": "top decoder layers that train (paper: 1)"})
    dtype: str = field(default="bfloat16", metadata={"help": "frozen-layer dtype: bfloat16 or float32"})
    n_steps: int = field(default=PPOConfig.n_steps, metadata={"help": "rollout length per environment"})
    n_epochs: int = field(default=PPOConfig.n_epochs, metadata={"help": "PPO epochs per update"})
    ent_coef: float = field(default=PPOConfig.ent_coef, metadata={"help": "entropy coefficient c2 (paper: 0)"})
    gamma: float = field(default=PPOConfig.gamma, metadata={"help": "discount γ per decision (paper: 0.8)"})
    prompt: str = field(default="paper", metadata={"help": f"prompt variant: {', '.join(PROMPT_VARIANTS)}"})
    legal_only: bool = field(default=False, metadata={
        "help": "give the actions that change nothing (a change off the road, the change under way asked for "
                "again) probability 0 (beyond the paper; default: the paper's three-way choice everywhere)"})
    commit_changes: bool = field(default=False, metadata={
        "help": "with --legal-only, also give the abort of a change under way probability 0 (a started change is "
                "the planner's to abort)"})
    decision_period: int = field(default=1, metadata={
        "help": "control steps (0.2 s each) per lateral decision, lane keep in between (larl.decision_period; "
                "paper: 1, a decision at every step)"})
    dwell: float = field(default=0.0, metadata={
        "help": "seconds after the ego's last lateral move (a change started or aborted) in which a decision's "
                "move is lane keep instead (larl.decision_period.LateralDwell; 0: none, the paper's)"})
    decision_reward: str = field(default="", metadata={
        "help": f"a decision's reward over its control steps: {' or '.join(DECISION_REWARDS)} (last: the last "
                "step's, as highway-env computes it; larl.decision_period); default: the algorithm's: sum for "
                "ppo-llm, last for the baselines"})
    warm_start: str = field(default="", metadata={
        "help": "a planner-only decider (e.g. rule) that the policy imitates before PPO (larl.warm_start); "
                "default: none (the paper's)"})
    resume: bool = field(default=False, metadata={"help": "continue the run in --out from its last checkpoint"})
    compile: bool = field(default=False, metadata={"help": "compile the frozen layers (TorchInductor: minutes of "
                                                           "compilation, then faster decisions)"})
    threads: int = field(default=0, metadata={"help": "torch threads of this process (0: torch's default, one "
                                                       "per core unless OMP_NUM_THREADS says otherwise); like "
                                                       "--compile, how to run, not what is trained"})
