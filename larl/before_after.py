"""Success per track of the runs before the safety layer (metrics version 1), kept for a paired
before/after table: ``python -m larl.before_after --ref adca6e6``.

The version-1 run directories were removed from the tree when the safety layer changed the
planner and the metrics (the report never mixes versions); git keeps them. This extracts their
per-track outcome (simulator, decider, planner variant, the checkpoint's training reward and
digest, scenario, track index, success) from the commit ``--ref`` into :data:`BEFORE_FILE`, which
``make report`` pairs with today's runs over the same seeds.
"""

from __future__ import annotations

import argparse
import subprocess
import tarfile
import tempfile
from pathlib import Path

import pandas as pd

from larl.evaluate import RUNS, read_run
from larl.paths import ROOT

BEFORE_FILE = RUNS.parent / "before_safety_layer.csv"


def extract(ref: str, out: Path = BEFORE_FILE) -> pd.DataFrame:
    """Write the per-track success of every run under ``eval/results/runs`` at commit ``ref``."""
    with tempfile.TemporaryDirectory() as tmp:
        archive = Path(tmp) / "runs.tar"
        subprocess.run(["git", "-C", str(ROOT), "archive", "-o", str(archive), ref, "eval/results/runs"], check=True)
        with tarfile.open(archive) as tar:
            tar.extractall(tmp, filter="data")
        rows = []
        for config_file in sorted((Path(tmp) / "eval" / "results" / "runs").glob("*/config.json")):
            config, tracks = read_run(config_file.parent)
            run = {"sim": config["sim"], "decider": config["decider"],
                   "planner_variant": config.get("planner_variant", "slack"),
                   "training_reward": (config.get("checkpoint_training") or {}).get("reward", ""),
                   "checkpoint_sha256": config.get("checkpoint_sha256") or ""}
            rows += [{**run, "scenario": t["scenario"], "index": t["index"], "success": bool(t["metrics"]["success"])}
                     for t in tracks]
    frame = pd.DataFrame(rows).sort_values(["sim", "decider", "planner_variant", "training_reward", "scenario",
                                            "index"])
    out.parent.mkdir(parents=True, exist_ok=True)
    frame.to_csv(out, index=False)
    return frame


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ref", required=True, help="the commit holding the version-1 runs")
    parser.add_argument("--out", type=Path, default=BEFORE_FILE)
    args = parser.parse_args(argv)
    frame = extract(args.ref, args.out)
    runs = frame.groupby(["sim", "decider", "planner_variant", "training_reward"]).ngroups
    print(f"{len(frame)} tracks of {runs} runs → {args.out}")


if __name__ == "__main__":
    main()
