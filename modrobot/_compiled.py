"""numba's ``njit`` as modrobot's compiled kernels use it (the design search's, the rollouts').

Each kernel is compiled once and kept in numba's on-disk cache (next to its source file,
or in numba's user cache when that folder is not writable), so that later processes load
it instead of compiling it. When neither can be written (a read-only install and no
writable home or ``NUMBA_CACHE_DIR``), numba refuses ``cache=True`` at import: the kernels
are then compiled in each process instead (slower to start, the same results).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

from numba import njit

F = TypeVar("F", bound=Callable[..., Any])


def kernel(**options: Any) -> Callable[[F], F]:
    """``njit(cache=True, **options)``, or ``njit(**options)`` when numba has nowhere
    to write its cache (typed as the function it compiles)."""

    def wrap(func: F) -> F:
        try:
            return cast(F, njit(cache=True, **options)(func))
        except RuntimeError:  # "cannot cache function ...: no locator available"
            return cast(F, njit(**options)(func))

    return wrap
