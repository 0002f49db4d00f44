"""Where larl's data lies: the committed SUMO networks (``sumo_scenarios/``) and ``eval/`` (protocols,
traffic variants, the shipped checkpoints, results). One place computes them.

In a source checkout (an editable install included) they are the repository's own folders. A
plain wheel (``pip install .``) carries the networks, protocols, variants and the protocols'
checkpoints as data files under ``<prefix>/share/larl/`` (``pyproject.toml``'s
``tool.setuptools.data-files``); results are then written under ``./eval/results`` of the
working directory.
"""

from __future__ import annotations

import sysconfig
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]  # the checkout (README, git) when there is one
CHECKOUT = (ROOT / "sumo_scenarios").is_dir() and (ROOT / "eval").is_dir()
DATA = ROOT if CHECKOUT else Path(sysconfig.get_path("data")) / "share" / "larl"
SUMO_SCENARIOS = DATA / "sumo_scenarios"
EVAL = DATA / "eval"
VARIANTS = EVAL / "variants"
RESULTS = (ROOT if CHECKOUT else Path.cwd()) / "eval" / "results"
README = ROOT / "README.md"  # its generated blocks are rewritten by the benchmarks and the report
