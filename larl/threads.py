"""The CPU threads torch uses in a process: ``--threads`` of ``larl.train`` and ``larl.evaluate``."""

from __future__ import annotations

import os


def cores() -> int:
    """The CPU cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def use_threads(threads: int = 0) -> int:
    """Give torch ``threads`` intra-op threads in this process (0: leave its setting alone — torch's
    default of one per core, unless ``OMP_NUM_THREADS`` or the caller set another) and return the count
    in use. TorchInductor's compiled kernels (``--compile``) are generated for this count (it is part
    of their cache key), so two one-thread jobs side by side on two cores each run one-thread kernels,
    not an OpenMP team whose second thread spins on the other job's core."""
    import torch

    if threads < 0:
        raise ValueError(f"threads must be >= 0 (0: torch's setting as it is), got {threads}")
    if threads:
        torch.set_num_threads(threads)
    return torch.get_num_threads()
