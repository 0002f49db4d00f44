"""Ship a training run as an evaluation checkpoint: ``python -m larl.ship RUN DEST``.

``DEST/checkpoints/last.pt`` gets what inference needs (θ_train, the heads, the policy's config and
step count) and no optimizer state, a third of the training checkpoint's size; the run's logs
(``progress.csv*``, TensorBoard events, ``summary.md``, ``training_curve.png``, ``command.txt``,
``args.json``, a warm start's ``warm_start.json``) are copied beside it. ``summary.md`` gains a line on
how the run's other training seeds are reproduced (``--seeds-note``). A ``DEST`` that already holds a
checkpoint is replaced only with ``--replace``.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from larl.checkpoint import load_checkpoint, save_checkpoint
from larl.warm_start import RECORD as WARM_START_RECORD

RUN_FILES = ("progress.csv*", "events.out.tfevents.*", "summary.md", "training_curve.png", "command.txt", "args.json",
             WARM_START_RECORD)
CHECKPOINT = Path("checkpoints") / "last.pt"


def ship(run: Path, dest: Path, seeds_note: str = "", replace: bool = False) -> Path:
    """Copy ``run`` to ``dest`` as an inference checkpoint (see the module docstring); the new path."""
    checkpoint = load_checkpoint(run / CHECKPOINT)
    if (dest / CHECKPOINT).exists() and not replace:
        raise FileExistsError(f"{dest} already holds a checkpoint; pass --replace to overwrite it")
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    for pattern in RUN_FILES:
        for path in sorted(run.glob(pattern)):
            shutil.copy2(path, dest / path.name)
    if seeds_note and (dest / "summary.md").is_file():
        with open(dest / "summary.md", "a") as f:
            f.write(f"\n{seeds_note}\n")
    return save_checkpoint(dest / CHECKPOINT, trainable=checkpoint["trainable"], optimizer=None,
                           num_timesteps=checkpoint["num_timesteps"], config=checkpoint["config"],
                           observation_dim=checkpoint["observation_dim"])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="training run directory (holds checkpoints/last.pt)")
    parser.add_argument("dest", type=Path, help="where the shipped checkpoint goes (eval/checkpoints/<name>)")
    parser.add_argument("--seeds-note", default="", help="a line for summary.md on the other training seeds")
    parser.add_argument("--replace", action="store_true", help="overwrite a checkpoint already at DEST")
    args = parser.parse_args(argv)
    try:
        path = ship(args.run, args.dest, args.seeds_note, args.replace)
    except (FileNotFoundError, FileExistsError, ValueError) as error:
        parser.error(str(error))
    print(f"shipped {args.run} → {path} ({path.stat().st_size / 2**20:.1f} MiB, no optimizer state)")


if __name__ == "__main__":
    main()
