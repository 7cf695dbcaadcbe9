"""Names of earlier releases that still work, with a ``DeprecationWarning`` naming the new one."""

from __future__ import annotations

import warnings
from typing import Any


def renamed_attribute(old: str, new: str, since: str) -> property:
    """A read-only property ``old`` that warns and returns the attribute ``new`` (renamed in release ``since``)."""

    def read(self: Any) -> Any:
        warnings.warn(f"{type(self).__name__}.{old} is {type(self).__name__}.{new} since {since}", DeprecationWarning, stacklevel=2)
        return getattr(self, new)

    return property(read, doc=f"Release {since}'s name of :attr:`{new}` (deprecated).")
