"""A rich progress bar with a line of live text below it, shared by ``train`` and
``design``."""

from __future__ import annotations

import contextlib
import sys
import threading
from collections.abc import Iterator
from typing import Any


class InfoBar:
    """The bar (label, bar, done of total, elapsed time and, with ``remaining``, the ETA)
    with a line of text below it, cut to the terminal's width; does nothing when
    ``enabled`` is false.

    Args:
        label: The bar's name, shown before it.
        total: Units of work in all (None: unknown).
        done: Units done already (a resumed run).
        enabled: Whether to draw anything.
        console: The rich console to draw on (default: a new one).
        remaining: Show the estimated time remaining.
        refresh_per_second: Redraws per second.
    """

    def __init__(
        self,
        label: str,
        total: int | None,
        *,
        done: int = 0,
        enabled: bool = True,
        console: Any = None,
        remaining: bool = False,
        refresh_per_second: float = 2,
    ) -> None:
        self.enabled = enabled
        self.info = ""
        if not enabled:
            return
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )
        from rich.text import Text

        outer = self

        class _Bar(Progress):
            def get_renderables(self) -> Any:
                yield self.make_tasks_table(self.tasks)
                if outer.info:
                    yield Text(outer.info, no_wrap=True, overflow="ellipsis")

        columns: list[Any] = [
            TextColumn(f"[bold]{label}"),
            BarColumn(bar_width=30),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
        ]
        if remaining:
            columns.append(TimeRemainingColumn())
        self.bar = _Bar(*columns, refresh_per_second=refresh_per_second, console=console)
        self.task = self.bar.add_task(label, total=total, completed=done)
        self.bar.start()

    def update(self, completed: int, info: str | None = None, total: int | None = None) -> None:
        """Move the bar to ``completed`` (and ``total``, when given); set the line below."""
        if not self.enabled:
            return
        if info is not None:
            self.info = info
        if total is None:
            self.bar.update(self.task, completed=completed)
        else:
            self.bar.update(self.task, completed=completed, total=total)

    def close(self) -> None:
        """Stop drawing."""
        if self.enabled:
            self.bar.stop()


@contextlib.contextmanager
def note_if_slow(message: str, *, after: float = 2.0, enabled: bool = True) -> Iterator[None]:
    """Print ``message`` on stderr if the block is still running ``after`` seconds in
    (a compile of numba kernels, say, where loading them from the cache is quick)."""
    if not enabled:
        yield
        return
    timer = threading.Timer(after, lambda: print(message, file=sys.stderr, flush=True))
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
