"""Benchmark helpers: what a report says about the CPU time it did not get."""

from __future__ import annotations

import subprocess
import sys
import time

from larl.benchmarks.common import contention_sentence, cpu_contention, cpu_ticks

BUSY = "import time\nend = time.time() + 2\nwhile time.time() < end: pass"


def test_a_process_that_is_not_ours_busy_beside_the_benchmark_counts_as_other_processes():
    since = cpu_ticks()
    # a grandchild, orphaned at once: its CPU time is never counted among this process's children
    spawn = f"import subprocess, sys; subprocess.Popen([sys.executable, '-c', {BUSY!r}])"
    subprocess.run([sys.executable, "-c", spawn], check=True)
    time.sleep(2.2)
    contention = cpu_contention(since)
    # one busy core of two (at least a third of one when the test runs beside others)
    assert contention["others"] > 0.15
    assert 0.0 <= contention["steal"] < 1.0
    assert "other processes" in contention_sentence(contention)
