"""Bounded per-process memos of models built from an assembly's content key."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from typing import Generic, TypeVar

V = TypeVar("V")


class Memo(Generic[V]):
    """The last ``size`` values built, by key, least recently used dropped first.

    Keys name content (an assembly's key and the options of what is built), so a hit is
    the value that would be built again. Values are shared: callers copy before changing.
    """

    def __init__(self, size: int) -> None:
        self.size = size
        self._values: OrderedDict[str, V] = OrderedDict()

    def get(self, key: str, make: Callable[[], V], *, store: bool = True) -> V:
        """The value of ``key``, built by ``make()`` on a miss (and kept when ``store``)."""
        value = self._values.get(key) if store else None
        if value is None:
            value = make()
            if store:
                self._values[key] = value
                while len(self._values) > self.size:
                    self._values.popitem(last=False)
        else:
            self._values.move_to_end(key)
        return value

    def clear(self) -> None:
        """Forget every value."""
        self._values.clear()

    def __len__(self) -> int:
        return len(self._values)
