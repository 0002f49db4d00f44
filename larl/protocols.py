"""The paper's evaluation protocols (``eval/protocols.json``): scenarios, track counts, seeds."""

from __future__ import annotations

import json
from dataclasses import dataclass

from larl.config import get_scenario
from larl.paths import EVAL

PROTOCOLS_FILE = EVAL / "protocols.json"


@dataclass(frozen=True)
class Protocol:
    name: str
    scenarios: tuple[str, ...]
    tracks: int
    seeds: tuple[int, ...]  # seeds[i] drives track i of every scenario


def _load() -> dict:
    return json.loads(PROTOCOLS_FILE.read_text())


def protocol_names() -> list[str]:
    return list(_load()["protocols"]) + ["all"]


def get_protocol(name: str, tracks: int | None = None) -> list[Protocol]:
    """The named protocol (``all`` = every one), optionally with only the first ``tracks`` tracks."""
    data = _load()
    names = list(data["protocols"]) if name == "all" else [name]
    unknown = [n for n in names if n not in data["protocols"]]
    if unknown:
        raise ValueError(f"unknown protocol {name!r}; known: {', '.join(protocol_names())}")
    if tracks is not None and tracks < 1:
        raise ValueError(f"tracks must be >= 1, got {tracks}")
    protocols = []
    for n in names:
        spec = data["protocols"][n]
        for scenario in spec["scenarios"]:
            get_scenario(scenario)  # fails loudly on a typo in the file
        count = spec["tracks"] if tracks is None else min(tracks, spec["tracks"])
        protocols.append(Protocol(n, tuple(spec["scenarios"]), count, tuple(data["seeds"][:count])))
    return protocols


def protocol_of(scenario: str) -> str:
    """The protocol that holds ``scenario`` (ValueError for one in none)."""
    for name, spec in _load()["protocols"].items():
        if scenario in spec["scenarios"]:
            return name
    raise ValueError(f"scenario {scenario!r} belongs to no protocol ({PROTOCOLS_FILE.name})")


def all_seeds() -> tuple[int, ...]:
    """The whole committed seed list (track i of any scenario uses seed i)."""
    return tuple(_load()["seeds"])


def default_tracks(scenario: str) -> int:
    """Tracks the protocols give ``scenario`` (the largest count if several; 100 if none does)."""
    counts = [spec["tracks"] for spec in _load()["protocols"].values() if scenario in spec["scenarios"]]
    return max(counts, default=100)
