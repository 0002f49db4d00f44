"""The robustness runs: every committed traffic variant (``eval/variants/*.toml``), each decider, on
the challenging protocol, in SUMO and in highway-env where the variant applies
(``make eval-robustness``; ``python -m larl.robustness --help``).

Each run is one ``python -m larl.evaluate … --variant FILE`` (its own process: libsumo holds one
simulation per process), written to ``eval/results/runs/<sim>__<decider>__<protocol>…__traffic-<name>``
and resumed track by track like any run. A variant a simulator cannot express is skipped with the
field that stops it. ``make report`` turns the runs into the robustness table and figure.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from larl.config import SIMULATORS
from larl.deciders import DECIDERS, decider_info
from larl.paper import TABLE_RESULTS
from larl.paths import VARIANTS
from larl.protocols import protocol_names
from larl.variants import VariantError, load_variant


def shown(path: Path) -> str:
    """``path`` as the command line (and so a run's ``summary.md``) shows it: relative to the working
    directory when it lies beneath it (the committed variants, run from the checkout), else as given."""
    relative = os.path.relpath(path)
    return path.as_posix() if relative.startswith("..") else Path(relative).as_posix()


def default_deciders() -> list[str]:
    """LA-RL, the planner-only deciders and the paper's baselines (the other methods of its Table II)."""
    baselines = [decider for decider, tag in TABLE_RESULTS if tag is None and decider != "larl"]
    return ["keep", "rule", "larl", *dict.fromkeys(baselines)]


def commands(variants: list[Path], deciders: list[str], sims: list[str], protocol: str, tracks: int | None,
             workers: int, threads: int = 0) -> tuple[list[list[str]], list[str]]:
    """The evaluation command lines to run, and a line per (variant, simulator) skipped and why."""
    runs, skipped = [], []
    for path in variants:
        variant = load_variant(path)
        for sim in sims:
            if (error := variant.unsupported_in(sim)) is not None:
                skipped.append(f"{variant.name} in {sim}: {error}")
                continue
            for decider in deciders:
                line = ["--sim", sim, "--decider", decider, "--protocol", protocol, "--variant", shown(path),
                        "--workers", str(workers), "--threads", str(threads)]
                line += ["--compile"] if decider_info(decider).llm else []
                line += [] if tracks is None else ["--tracks", str(tracks)]
                runs.append(line)
    return runs, skipped


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", type=Path, nargs="*", default=None,
                        help=f"variant files (default: every {VARIANTS}/*.toml)")
    defaults = default_deciders()
    parser.add_argument("--deciders", nargs="+", default=defaults,
                        help=f"of {', '.join(DECIDERS)} (default: {' '.join(defaults)})")
    parser.add_argument("--sims", nargs="+", default=list(SIMULATORS), choices=SIMULATORS)
    parser.add_argument("--protocol", default="challenging")
    parser.add_argument("--tracks", type=int, default=None, help="only the first N tracks of each scenario")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--threads", type=int, default=0, help="torch threads of each run (larl.evaluate --threads)")
    args = parser.parse_args(argv)
    unknown = [d for d in args.deciders if d not in DECIDERS]
    if unknown:
        parser.error(f"unknown decider {unknown[0]!r}; known: {', '.join(DECIDERS)}")
    if args.protocol not in protocol_names():
        parser.error(f"unknown protocol {args.protocol!r}; known: {', '.join(protocol_names())}")
    for option, value, least in (("--tracks", args.tracks, 1), ("--workers", args.workers, 1),
                                 ("--threads", args.threads, 0)):
        if value is not None and value < least:
            parser.error(f"{option} must be >= {least}, got {value}")
    variants = args.variants if args.variants else sorted(VARIANTS.glob("*.toml"))
    try:
        runs, skipped = commands(variants, args.deciders, args.sims, args.protocol, args.tracks, args.workers,
                                 args.threads)
    except VariantError as error:  # every file is checked before anything runs
        parser.error(str(error))
    for line in skipped:
        print(f"skipped: {line}")
    for k, line in enumerate(runs, start=1):
        print(f"[{k}/{len(runs)}] python -m larl.evaluate {' '.join(line)}", flush=True)
        status = subprocess.run([sys.executable, "-m", "larl.evaluate", *line]).returncode
        if status:  # each run keeps its finished tracks: the same command resumes
            sys.exit(f"error: run {k} of {len(runs)} stopped (exit status {status}); rerun to resume where it stopped")


if __name__ == "__main__":
    main()
