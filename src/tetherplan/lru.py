"""A bounded least-recently-used cache, for what a long-lived process computes once per key and
asks for again (geometry pools, finger placements, straight-transfer and reach verdicts, node
loads, the cache entries read from disk)."""

from __future__ import annotations

import threading
import weakref
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any


class Lru:
    """At most ``size`` entries; the least recently used is dropped first."""

    def __init__(self, size: int):
        self.size = size
        self._entries: OrderedDict = OrderedDict()
        self._lock = threading.Lock()  # a process-wide cache is shared by a worker's threads

    def get(self, key: Hashable, make: Callable[[], Any]) -> Any:
        """The value under ``key``, made (and kept) when absent; ``make`` runs outside the lock."""
        with self._lock:
            if key in self._entries:
                self._entries.move_to_end(key)
                return self._entries[key]
        value = make()
        with self._lock:
            self._entries[key] = value
            while len(self._entries) > self.size:
                self._entries.popitem(last=False)
        return value

    def __len__(self) -> int:
        return len(self._entries)


class PerOwner:
    """One :class:`Lru` of ``size`` per owner (a work cell: what it holds is a pure function of the
    cell and the key), dropped with the owner."""

    def __init__(self, size: int):
        self.size = size
        self._caches: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def get(self, owner: object, key: Hashable, make: Callable[[], Any]) -> Any:
        return self._caches.setdefault(owner, Lru(self.size)).get(key, make)

    def entries(self, owner: object) -> int:
        """How many values ``owner`` has."""
        return len(self._caches.get(owner, ()))

    def forget(self, owner: object) -> None:
        """Drop what ``owner`` has."""
        self._caches.pop(owner, None)
