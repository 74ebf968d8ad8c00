"""A bounded least-recently-used cache, the one owner type of every process-wide cache.

The caches of the package and their sizes are listed in :mod:`gatherzoo.planner.cache`. Keys
must be hashable (scenarios and plans are keyed by canonical JSON or content hashes there).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

from gatherzoo.utils.checks import integer

__all__ = ["LRUCache"]

K = TypeVar("K", bound=Hashable)
V = TypeVar("V")


class LRUCache(Generic[K, V]):
    """At most ``maxsize`` values by key; a new entry evicts the least recently used one.

    ``name`` says what the cache holds (in errors and ``repr``). Not thread-safe: each process
    owns its own caches.
    """

    def __init__(self, maxsize: int, name: str) -> None:
        self.maxsize = integer(f"LRUCache {name!r} maxsize", maxsize, low=1)
        self.name = name
        self._entries: OrderedDict[K, V] = OrderedDict()

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, key: object) -> bool:
        return key in self._entries

    def __repr__(self) -> str:
        return f"LRUCache({self.name!r}, {len(self)}/{self.maxsize})"

    def get(self, key: K) -> V | None:
        """The value of ``key`` (now the most recently used), or None."""
        if key not in self._entries:
            return None
        self._entries.move_to_end(key)
        return self._entries[key]

    def put(self, key: K, value: V) -> None:
        """Store ``value`` under ``key``, evicting the least recently used entry if full."""
        self._entries[key] = value
        self._entries.move_to_end(key)
        while len(self._entries) > self.maxsize:
            self._entries.popitem(last=False)

    def get_or_compute(self, key: K, compute: Callable[[], V]) -> V:
        """The value of ``key``, computed by ``compute()`` and stored when absent."""
        if key in self._entries:
            self._entries.move_to_end(key)
            return self._entries[key]
        value = compute()
        self.put(key, value)
        return value

    def clear(self) -> None:
        self._entries.clear()
