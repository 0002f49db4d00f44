"""Shared helpers for the benchmarks: machine description, robust statistics, report files."""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path
from typing import NamedTuple

import numpy as np

from larl.paths import README, RESULTS
from larl.readme import splice


def machine() -> str:
    """One line naming the CPU, core count and Python."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}"


class CpuReading(NamedTuple):
    """Jiffies of all CPUs so far (from /proc/stat) and this process's CPU seconds."""
    steal: int
    total: int
    idle: int  # idle + iowait
    own_s: float  # this process and its waited-for children


def cpu_ticks() -> CpuReading:
    """The CPU counters now (all zero where /proc/stat is unavailable)."""
    try:
        fields = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    except (OSError, ValueError):
        return CpuReading(0, 0, 0, 0.0)
    own = os.times()
    return CpuReading(fields[7] if len(fields) > 7 else 0, sum(fields[:8]),
                      fields[3] + (fields[4] if len(fields) > 4 else 0),
                      own.user + own.system + own.children_user + own.children_system)


def cpu_contention(since: CpuReading) -> dict[str, float]:
    """Shares of all CPU time since ``since`` (a :func:`cpu_ticks` reading) that did not go to
    this benchmark: ``steal``, what the hypervisor gave to other guests, and ``others``, what other
    processes on this machine used (an evaluation running beside it, say). Either one is why
    absolute timings drift; a ratio measured in the same run holds better."""
    now = cpu_ticks()
    span = max(now.total - since.total, 1)
    steal = now.steal - since.steal
    busy = span - (now.idle - since.idle) - steal
    own = (now.own_s - since.own_s) * os.sysconf("SC_CLK_TCK")
    return {"steal": steal / span, "others": max(busy - own, 0.0) / span}


def contention_sentence(contention: dict[str, float]) -> str:
    """The reports' sentence on :func:`cpu_contention`."""
    return (f"CPU time not ours during the run: {contention['steal']:.0%} steal (the hypervisor gave these cores to "
            f"other guests), {contention['others']:.0%} other processes on this machine.")


def summary_ms(seconds: list[float]) -> dict[str, float]:
    """Median and p95 of a list of durations, in milliseconds."""
    values = np.asarray(seconds) * 1e3
    return {"median_ms": float(np.median(values)), "p95_ms": float(np.percentile(values, 95)), "n": len(values)}


def write_report(name: str, lines: list[str], data: dict, results: Path = RESULTS,
                 readme_file: Path | None = README) -> Path:
    """Print ``lines`` and write them (Markdown) and ``data`` (JSON) under ``results``.

    If ``readme_file`` has a ``<!-- NAME:start -->`` … ``<!-- NAME:end -->`` block, the report
    replaces its content, so the README quotes exactly what the command produced.
    """
    results.mkdir(parents=True, exist_ok=True)
    text = "\n".join(lines) + "\n"
    print(text)
    (results / f"{name}.md").write_text(text)
    (results / f"{name}.json").write_text(json.dumps(data, indent=2) + "\n")
    # the report without its title, its headings nested under the README's section
    splice(readme_file, name, "\n".join(f"##{line}" if line.startswith("## ") else line for line in lines[1:]))
    return results / f"{name}.md"
