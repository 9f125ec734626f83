"""Timing helpers shared by the benchmarks: the median wall time of repeated calls, and the
CPU the figures were measured on."""

from __future__ import annotations

import platform
import statistics
import time
from pathlib import Path
from typing import Any
from collections.abc import Callable


def timed(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """Median wall time of fn() over ``repeat`` calls (s), and the last call's result."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def median_time(fn: Callable[[], Any], repeat: int) -> float:
    """Median wall time of fn() over ``repeat`` calls, s."""
    return timed(fn, repeat)[0]


def cpu_name() -> str:
    """The CPU's model name (Linux), else what platform says."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"
