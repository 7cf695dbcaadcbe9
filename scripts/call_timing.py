"""One timing loop for the comparison scripts and their workers, which run in other environments (VAMP's)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def per_call_s(call: Callable[[object], object], items: list, repeats: int) -> tuple[list[bool], float]:
    """Each item's verdict, and the median over ``repeats`` loops of the seconds per call."""
    verdicts = [bool(call(item)) for item in items]
    loops = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for item in items:
            call(item)
        loops.append((time.perf_counter() - t0) / len(items))
    return verdicts, statistics.median(loops)
