"""Where larl's data lies: the repository's ``sumo_scenarios/`` (committed networks) and ``eval/``
(protocols, traffic variants, checkpoints, results). One place computes the root."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUMO_SCENARIOS = ROOT / "sumo_scenarios"
EVAL = ROOT / "eval"
RESULTS = EVAL / "results"
VARIANTS = EVAL / "variants"
