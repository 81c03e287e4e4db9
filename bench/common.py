"""Shared helpers for benchmarks: timing and one result row type.

Every benchmark measures its subject and a baseline in the same run, so the
ratio is meaningful on a shared, noisy machine; absolute figures are printed
too, next to the goal they are judged against.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class BenchRow:
    """One benchmark figure with its same-run baseline.

    ``ratio`` is baseline / figure for times (bigger is better) unless the
    benchmark says otherwise in ``note``.
    """

    name: str
    figure: float
    unit: str
    baseline_name: str = ""
    baseline: float = float("nan")
    ratio: float = float("nan")
    goal: str = ""
    note: str = ""


def median_time_s(fn: Callable[[], object], repeats: int = 7, warmup: int = 1) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls, after ``warmup`` calls."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def format_table(rows: list[BenchRow]) -> str:
    """Render rows as a fixed-width text table."""
    head = (f"{'benchmark':44s} {'figure':>12s} {'unit':8s} {'baseline':>12s} {'ratio':>9s}"
            "  goal / note")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r.name:44s} {r.figure:12.4g} {r.unit:8s} {r.baseline:12.4g} {r.ratio:9.3g}  "
            f"{r.goal}{'; ' if r.goal and r.note else ''}{r.note}"
        )
    return "\n".join(lines)
