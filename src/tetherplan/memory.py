"""Giving the heap's free pages back to the operating system after a plan.

A long search (BIT* growing its graph for 30 s) takes tens of megabytes that glibc's allocator
keeps after they are freed, so a process planning for hours would carry its largest plan's peak
for good (``scripts/soak.py``: +22 MB after one such plan, of a 300 MB process).  ``malloc_trim(0)``
returns the free pages (1–5 ms on this cell's heap); where the C library has no such call (macOS,
musl) nothing is done.
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Callable


@functools.cache
def _malloc_trim() -> Callable[[int], int] | None:
    try:
        return ctypes.CDLL("libc.so.6").malloc_trim
    except (OSError, AttributeError):
        return None


def release_free_heap() -> None:
    trim = _malloc_trim()
    if trim is not None:
        trim(0)
