"""The LLM actor-critic of Section IV-B as a Stable-Baselines3 policy.

observation (TrafficState encoding) → prompt suffix → SmolLM2 (frozen layers, cached prefix;
trainable top) → hidden state at the last prompt token → MLP policy head (3 logits) and a
separate MLP value head (fp32).

The frozen layers' output for every observation seen during a rollout is memoised (keyed by
the observation's bytes), so PPO's epochs over the rollout buffer recompute only the trainable
layer(s) and the heads. ``LLMActorCriticPolicy.clear_cache`` is called at each rollout start
(:class:`larl.train.TrainCallback`).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from functools import partial

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from larl.config import COMPILED_WEIGHTS
from larl.model_files import load_tokenizer, model_dir
from larl.planner.reference import legal_actions
from larl.policy.backbone import Backbone
from larl.policy.compiled import compile_frozen
from larl.policy.llama import MATRICES, QUANTIZED
from larl.policy.weights import load_weights
from larl.prompt import PromptTemplate
from larl.state import decode

DEFAULT_NET_ARCH = {"pi": [256], "vf": [256]}
# how compile_backbone can hold the frozen weights → bits of their codes (None: bf16, no codes)
WEIGHT_FORMATS = {"bf16": None, **{f"int{bits}": bits for bits in QUANTIZED}}


class LLMFeaturesExtractor(BaseFeaturesExtractor):
    """Observation batch → (B, hidden) features from the SmolLM2 backbone."""

    def __init__(self, observation_space: spaces.Box, model: str | None = None, trainable_layers: int = 1,
                 dtype: str = "bfloat16", max_cached: int = 8192, prompt: str = "paper") -> None:
        backbone = Backbone.from_pretrained(model, trainable_layers=trainable_layers, frozen_dtype=dtype)
        super().__init__(observation_space, features_dim=backbone.hidden_size)
        self.backbone = backbone
        self.model = model
        self.tokenizer = load_tokenizer(model)
        self.template = PromptTemplate.from_tokenizer(self.tokenizer, prompt)
        self.backbone.set_prefix(torch.tensor(self.tokenizer.encode(self.template.prefix)))
        self.max_cached = max_cached
        self._cache: dict[bytes, torch.Tensor] = {}

    def clear_cache(self, suffixes: bool = False) -> None:
        """Forget the memoised frozen activations (and, with ``suffixes``, the suffixes kept for reuse)."""
        self._cache.clear()
        if suffixes:
            self.backbone.suffix_cache.clear()

    def suffix_tokens(self, observations: np.ndarray) -> list[tuple[int, ...]]:
        """The suffix token ids of each observation's prompt."""
        return [tuple(self.tokenizer.encode(self.template.suffix(decode(row)))) for row in observations]

    def frozen_hidden(self, observations: torch.Tensor) -> list[torch.Tensor]:
        """Per observation, the (T_i, D) hidden states at layer N_f (memoised)."""
        rows = observations.detach().cpu().numpy()
        keys = [row.tobytes() for row in rows]
        missing = [i for i, key in enumerate(keys) if key not in self._cache]
        if missing:
            if len(self._cache) + len(missing) > self.max_cached:
                self._cache.clear()
            hidden = self.backbone.frozen_sequences(self.suffix_tokens(rows[missing]))
            self._cache.update((keys[i], h) for i, h in zip(missing, hidden, strict=True))
        return [self._cache[key] for key in keys]

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        sequences = self.frozen_hidden(observations)
        last = torch.tensor([len(s) - 1 for s in sequences])
        padded = nn.utils.rnn.pad_sequence(sequences, batch_first=True)
        return self.backbone.top_forward(padded, last)


def _no_optimizer(*_args, **_kwargs) -> None:
    """Stands in for the optimizer class while SB3 builds the policy (see ``_build``)."""
    return None


class LLMActorCriticPolicy(ActorCriticPolicy):
    """SB3 actor-critic whose shared features extractor is the SmolLM2 backbone.

    Plain-data kwargs (saved with checkpoints): ``model`` (None = bundled SmolLM2, or a local
    directory), ``trainable_layers`` (top decoder layers that train, default 1 = the paper),
    ``dtype`` of the frozen layers ("bfloat16" or "float32"), ``prompt`` variant (:mod:`larl.prompt`),
    ``legal_only`` (beyond the paper): the actions that change nothing in a state
    (:func:`larl.planner.reference.legal_actions`: a change off the road, the change under way asked
    for again) get probability 0, in acting and in PPO's log-probabilities and entropy alike;
    ``commit_changes`` (with ``legal_only``) also the abort of the change under way, so that a change
    once started is driven to its end unless the planner aborts it.
    """

    def __init__(self, observation_space, action_space, lr_schedule, model: str | None = None,
                 trainable_layers: int = 1, dtype: str = "bfloat16", prompt: str = "paper", legal_only: bool = False,
                 commit_changes: bool = False, net_arch=None, **kwargs) -> None:
        if commit_changes and not legal_only:
            raise ValueError("commit_changes masks the abort of a change: it needs legal_only")
        kwargs.update(features_extractor_class=LLMFeaturesExtractor, share_features_extractor=True,
                      features_extractor_kwargs={"model": model, "trainable_layers": trainable_layers,
                                                 "dtype": dtype, "prompt": prompt})
        super().__init__(observation_space, action_space, lr_schedule,
                         net_arch=DEFAULT_NET_ARCH if net_arch is None else net_arch, **kwargs)
        self.legal_only, self.commit_changes = legal_only, commit_changes
        self._legal: torch.Tensor | None = None  # (B, 3) bool: the legal actions of the batch being evaluated

    def _build(self, lr_schedule) -> None:
        """SB3's build without orthogonal init of the backbone and without its optimizer: the
        optimizer (over θ_train, θ_P, θ_V only; the frozen weights have no gradient and are not
        handed to it) is built on first use, so a policy loaded for evaluation never builds one
        (building the first torch optimizer imports TorchDynamo: seconds of start-up)."""
        ortho_init, self.ortho_init = self.ortho_init, False
        optimizer_class, self.optimizer_class = self.optimizer_class, _no_optimizer
        super()._build(lr_schedule)
        self.ortho_init, self.optimizer_class = ortho_init, optimizer_class
        if ortho_init:
            for module, gain in ((self.mlp_extractor, np.sqrt(2)), (self.action_net, 0.01), (self.value_net, 1.0)):
                module.apply(partial(self.init_weights, gain=gain))
        self._initial_lr = lr_schedule(1)
        self._optimizer = None

    @contextmanager
    def _legal_actions_of(self, obs: torch.Tensor) -> Iterator[None]:
        """While SB3 evaluates ``obs``, hold its legal-action mask for ``_get_action_dist_from_latent``."""
        if self.legal_only:
            rows = obs.detach().cpu().numpy()
            self._legal = torch.tensor([legal_actions(decode(row), self.commit_changes) for row in rows])
        try:
            yield
        finally:
            self._legal = None

    def _get_action_dist_from_latent(self, latent_pi: torch.Tensor):
        distribution = super()._get_action_dist_from_latent(latent_pi)
        if self._legal is None:
            return distribution
        logits = distribution.distribution.logits.masked_fill(~self._legal, torch.finfo(latent_pi.dtype).min)
        return self.action_dist.proba_distribution(action_logits=logits)

    def forward(self, obs: torch.Tensor, deterministic: bool = False):
        with self._legal_actions_of(obs):
            return super().forward(obs, deterministic)

    def evaluate_actions(self, obs: torch.Tensor, actions: torch.Tensor):
        with self._legal_actions_of(obs):
            return super().evaluate_actions(obs, actions)

    def get_distribution(self, obs: torch.Tensor):
        with self._legal_actions_of(obs):
            return super().get_distribution(obs)

    @property
    def optimizer(self) -> torch.optim.Optimizer:
        if self._optimizer is None:
            self._optimizer = self.optimizer_class(self.trainable_parameters(), lr=self._initial_lr,
                                                   **self.optimizer_kwargs)
        return self._optimizer

    @optimizer.setter
    def optimizer(self, optimizer: torch.optim.Optimizer | None) -> None:
        self._optimizer = optimizer

    def trainable_parameters(self) -> list[nn.Parameter]:
        return [p for p in self.parameters() if p.requires_grad]

    def trainable_state_dict(self) -> dict[str, torch.Tensor]:
        """θ_train, θ_P, θ_V by name (what a checkpoint stores; not the frozen weights)."""
        names = {name for name, p in self.named_parameters() if p.requires_grad}
        return {name: t.detach().clone() for name, t in self.state_dict().items() if name in names}

    def load_trainable_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        expected = {name: p for name, p in self.named_parameters() if p.requires_grad}
        if set(state) != set(expected):
            missing, extra = sorted(set(expected) - set(state)), sorted(set(state) - set(expected))
            raise ValueError(f"checkpoint does not match this policy: missing {missing[:3]}, unexpected {extra[:3]}")
        for name, tensor in state.items():
            if tensor.shape != expected[name].shape:
                raise ValueError(f"checkpoint tensor {name} has shape {tuple(tensor.shape)}, "
                                 f"the policy expects {tuple(expected[name].shape)}")
        self.load_state_dict(state, strict=False)

    def clear_cache(self, suffixes: bool = False) -> None:
        self.features_extractor.clear_cache(suffixes)

    def compile_backbone(self, weights: str = COMPILED_WEIGHTS) -> str:
        """Compile the frozen layers (:func:`compile_frozen_layers`); a line saying what was compiled."""
        return compile_frozen_layers(self.features_extractor, weights)

    def action_probabilities(self, observations: np.ndarray) -> np.ndarray:
        """π(a|s) for a batch of observations (B, obs_dim), as numpy (B, 3)."""
        with torch.no_grad():
            obs = torch.as_tensor(np.asarray(observations), dtype=torch.float32)
            return self.get_distribution(obs).distribution.probs.numpy()


def compile_frozen_layers(extractor: LLMFeaturesExtractor, weights: str = COMPILED_WEIGHTS) -> str:
    """Compile an extractor's frozen layers (:func:`larl.policy.compiled.compile_frozen`)
    with their weights held as ``weights``: "int8" (``--compile``: the fastest on this project's
    2-core CPU, ``make bench-policy``), "int4" (where the model's lie on a 4-bit grid) or "bf16";
    returns a line saying what was compiled."""
    if weights not in WEIGHT_FORMATS:
        raise ValueError(f"unknown weight format {weights!r}; known: {', '.join(WEIGHT_FORMATS)}")
    bits = WEIGHT_FORMATS[weights]
    fp32 = None if bits is None else load_weights(model_dir(extractor.model))[1]
    errors = compile_frozen(extractor.backbone, bits, fp32)
    if bits is None:
        return "frozen layers compiled (bf16 weights)"
    total = len(extractor.backbone.frozen) * len(MATRICES)
    held = f" (largest weight error {max(errors):.2g})" if errors else ""
    return f"frozen layers compiled: {len(errors)} of {total} weight matrices {weights}{held}, the others bf16"


def check_checkpoint(path, observation_space: spaces.Box) -> dict:
    """Load a larl checkpoint and check it fits ``observation_space``; a ``ValueError`` naming the
    mismatch if it was trained on another observation layout (corrupt files: see load_checkpoint)."""
    from larl.checkpoint import load_checkpoint

    checkpoint = load_checkpoint(path)
    expected = int(np.prod(observation_space.shape))
    if checkpoint["observation_dim"] != expected:
        raise ValueError(f"{path} was trained on observations of size {checkpoint['observation_dim']}, "
                         f"this environment produces {expected}")
    return checkpoint


def load_policy(path, observation_space: spaces.Box, action_space: spaces.Discrete,
                dtype: str | None = None) -> LLMActorCriticPolicy:
    """Rebuild a trained policy from a larl checkpoint (inference mode); ``dtype`` overrides the
    frozen layers' dtype it was trained with.

    A checkpoint for another observation layout, or one whose parameters do not fit the
    policy it describes, is a ``ValueError`` naming the mismatch.
    """
    checkpoint = check_checkpoint(path, observation_space)
    kwargs = dict(checkpoint["config"]["policy_kwargs"], **({"dtype": dtype} if dtype else {}))
    policy = LLMActorCriticPolicy(observation_space, action_space, lambda _: 0.0, **kwargs)
    policy.load_trainable_state_dict(checkpoint["trainable"])
    policy.set_training_mode(False)
    policy.trained_with = checkpoint["config"].get("args", {})  # the TrainArgs of its run (as a dict)
    return policy
