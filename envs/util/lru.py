"""A thread-safe least-recently-used map bounded by the summed sizes of its values: the one
mechanism behind the process-wide memos (the scenarios' resampled samples,
:mod:`washout_gym.envs.scenarios.memo`; the parsed YAML documents,
:func:`washout_gym.envs.util.reading.parse_yaml`)."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any


class BoundedLRU:
    """Values with a size (any unit: bytes, characters) under hashable keys, at most
    ``bound()`` in all (read at each :meth:`put`, so an environment variable behind it takes
    effect at once; 0 stores nothing); the least recently used dropped first.

    Attributes:
        hits, misses: lookups answered and not answered.
    """

    def __init__(self, bound: Callable[[], int]) -> None:
        self._bound = bound
        self._items: OrderedDict[Hashable, tuple[Any, int]] = OrderedDict()
        self._size = 0
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def get(self, key: Hashable) -> Any:
        """The value stored under ``key`` (now the most recently used), or None."""
        with self._lock:
            item = self._items.get(key)
            if item is None:
                self.misses += 1
                return None
            self._items.move_to_end(key)
            self.hits += 1
            return item[0]

    def put(self, key: Hashable, value: Any, size: int) -> None:
        """Store ``value`` (of ``size``) under ``key``, dropping the least recently used
        entries beyond the bound (a value larger than the bound is not stored)."""
        bound = self._bound()
        with self._lock:
            old = self._items.pop(key, None)
            if old is not None:
                self._size -= old[1]
            if size > bound:
                return
            self._items[key] = (value, size)
            self._size += size
            while self._size > bound:
                _, (_, n) = self._items.popitem(last=False)
                self._size -= n

    def clear(self) -> None:
        """Forget every entry (and the counts)."""
        with self._lock:
            self._items.clear()
            self._size = 0
            self.hits = self.misses = 0

    def __len__(self) -> int:
        return len(self._items)

    @property
    def size(self) -> int:
        """The summed sizes of the entries held."""
        return self._size
