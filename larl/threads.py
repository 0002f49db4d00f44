"""The CPU threads torch uses in a process: ``--threads`` of ``larl.train`` and ``larl.evaluate``."""

from __future__ import annotations

import os


def cores() -> int:
    """The CPU cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def use_threads(threads: int = 0) -> int:
    """Give torch ``threads`` intra-op threads in this process (0: one per core, torch's default) and
    return the count. TorchInductor's compiled kernels (``--compile``) are generated for this count
    (it is part of their cache key), so two one-thread jobs side by side on two cores each run
    one-thread kernels, not an OpenMP team whose second thread spins on the other job's core."""
    import torch

    if threads < 0:
        raise ValueError(f"threads must be >= 0 (0: one per core), got {threads}")
    count = threads or cores()
    torch.set_num_threads(count)
    return count
