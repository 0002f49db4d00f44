"""The structured prompt of Section IV-B, built deterministically from a ``TrafficState``.

The prompt is the model's chat template around one user message made of five parts: Task
Definition, Traffic Preference, Decision Cautions, Available Actions (constant) and Current
Scenario (changes every step). It is split as ``prefix + suffix``: the prefix (system turn and
the four constant parts) is the same for every decision, so its key/value cache can be
computed once; the suffix is the scenario text plus the template's closing tokens. Numbers
are whole metres and m/s with the units stated once in the header, because each digit and
each unit costs a token at every decision.

Variants (``PROMPT_VARIANTS``; a policy's ``prompt`` keyword, saved with its checkpoint):
``paper`` (default) is the above; ``informed`` adds, beyond the paper, the time to collision with
each lane's front vehicle while the ego closes in on it (``ttc`` [s], below ``PROMPT_TTC_LIMIT``)
and the actions that are legal now (a change off the road is not; during a change lane keep
continues it and the opposite change aborts it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from larl.config import ACTION_NAMES, CONTROL_STEP, HIGHWAY_SPEED_LIMIT, ObservationConfig
from larl.planner.reference import legal_actions
from larl.reward import longitudinal_gap_ttc
from larl.state import TrafficState, VehicleState

if TYPE_CHECKING:
    from larl.policy.tokenizer import PromptTokenizer

SYSTEM = "You are the decision module of an autonomous ego vehicle on a multi-lane highway."
TASK_DEFINITION = (
    f"Task Definition: every {CONTROL_STEP:g} s choose the ego's next lateral action; a safety planner turns it "
    "into acceleration and steering."
)
TRAFFIC_PREFERENCE = (
    f"Traffic Preference: drive close to {HIGHWAY_SPEED_LIMIT:g} m/s, overtake slower vehicles, and change lanes "
    "when an adjacent lane offers more space or speed."
)
DECISION_CAUTIONS = (
    "Decision Cautions: do not change into a lane with a vehicle alongside or a close slower front vehicle; "
    "avoid needless lane changes; lanes are numbered from 0 (leftmost); gaps are bumper to bumper."
)
AVAILABLE_ACTIONS = "Available Actions: " + ", ".join(f"{i} = {name}" for i, name in enumerate(ACTION_NAMES)) + "."
SCENARIO_HEADER = "Current Scenario (front and rear vehicle of each lane as gap in m / speed in m/s):\n"
_SENTINEL = "\x00SCENARIO\x00"
PROMPT_VARIANTS = ("paper", "informed")
PROMPT_TTC_LIMIT = 10.0  # [s] [choice] the informed prompt states a front vehicle's TTC below this


def constant_text() -> str:
    """The user message up to the scenario: the four constant parts and the scenario header."""
    return "\n".join((TASK_DEFINITION, TRAFFIC_PREFERENCE, DECISION_CAUTIONS, AVAILABLE_ACTIONS, SCENARIO_HEADER))


def _gap(ego: VehicleState, other: VehicleState) -> int:
    return round(abs(other.x - ego.x) - 0.5 * (other.length + ego.length))


def _lane_line(state: TrafficState, lane: int, label: str, config: ObservationConfig, ttc: bool) -> str:
    if not 0 <= lane < state.lanes:
        return f"{label}: does not exist"
    ego, parts = state.ego, []
    for word, vehicle in (("front", state.leader(lane)), ("rear", state.follower(lane))):
        if vehicle is None or abs(vehicle.x - ego.x) > config.prompt_range:
            parts.append(f"{word} none")
        else:
            parts.append(f"{word} {_gap(ego, vehicle)}/{round(vehicle.vx)}")
            time_to_collision = longitudinal_gap_ttc(ego, vehicle)[1] if word == "front" else float("inf")
            if ttc and time_to_collision < PROMPT_TTC_LIMIT:
                parts[-1] += f" ttc {round(time_to_collision)}"
    return f"{label}: " + ", ".join(parts)


def _legal_line(state: TrafficState) -> str:
    legal = ", ".join(str(a) for a, ok in enumerate(legal_actions(state)) if ok)
    return f"legal now: {legal}" + (" (1 continues the change, the other aborts it)" if state.changing else "")


def scenario_text(state: TrafficState, config: ObservationConfig | None = None, variant: str = "paper") -> str:
    """Current Scenario: the ego's lane and speed, then leader/follower per lane (ego, left, right);
    the ``informed`` variant adds front TTCs and the legal actions."""
    if variant not in PROMPT_VARIANTS:
        raise ValueError(f"unknown prompt variant {variant!r}; known: {', '.join(PROMPT_VARIANTS)}")
    config, informed = config or ObservationConfig(), variant == "informed"
    lane = state.lane_of(state.ego.y)
    lines = [f"ego: lane {lane} of {state.lanes}, {round(state.ego.vx)} m/s"]
    if state.changing:
        lines[0] += f", changing to lane {state.target_lane}"
    lines.append(_lane_line(state, lane, "same lane", config, informed))
    lines.append(_lane_line(state, lane - 1, "left lane", config, informed))
    lines.append(_lane_line(state, lane + 1, "right lane", config, informed))
    if informed:
        lines.append(_legal_line(state))
    return "\n".join(lines)


@dataclass(frozen=True)
class PromptTemplate:
    """The chat template split around the scenario text (computed once per tokenizer)."""

    prefix: str  # constant: everything before the scenario text
    closing: str  # constant: the template's tokens after the user message
    variant: str = "paper"  # PROMPT_VARIANTS

    @classmethod
    def from_tokenizer(cls, tokenizer: PromptTokenizer, variant: str = "paper") -> PromptTemplate:
        if variant not in PROMPT_VARIANTS:
            raise ValueError(f"unknown prompt variant {variant!r}; known: {', '.join(PROMPT_VARIANTS)}")
        messages = [{"role": "system", "content": SYSTEM}, {"role": "user", "content": constant_text() + _SENTINEL}]
        text = tokenizer.apply_chat_template(messages, add_generation_prompt=True)
        prefix, closing = text.split(_SENTINEL)
        return cls(prefix, closing, variant)

    def suffix(self, state: TrafficState, config: ObservationConfig | None = None) -> str:
        """The per-decision part: scenario text and the closing template tokens."""
        return scenario_text(state, config, self.variant) + self.closing

    def full(self, state: TrafficState, config: ObservationConfig | None = None) -> str:
        return self.prefix + self.suffix(state, config)
