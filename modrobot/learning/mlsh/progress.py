"""The training progress bar: a rich bar with a line of live metrics below it."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..results.evaluate import EvalResult


class Progress:
    """A rich progress bar (the bar, iterations done, elapsed time, ETA) with a line of
    live metrics below it, cut to the terminal's width (off when ``enabled`` is false)."""

    def __init__(self, total: int, done: int, enabled: bool, console: Any = None) -> None:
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

        self.bar = _Bar(
            TextColumn("[bold]train"),
            BarColumn(bar_width=30),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            refresh_per_second=2,
            console=console,
        )
        self.task = self.bar.add_task("train", total=total, completed=done)
        self.bar.start()

    def update(self, row: dict[str, Any], ev: EvalResult | None) -> None:
        if not self.enabled:
            return
        info = (
            f"{row['steps_per_s']:,.0f} steps/s  {row['phase']}  "
            f"train {row['train_distance_mm']:.2f} mm"
        )
        if ev is not None:
            info += f"  eval@{ev.iteration} " + " ".join(
                f"{n}:{d:.2f}" for n, d in ev.per_task_mm().items()
            )
        self.info = info
        self.bar.update(self.task, completed=row["iteration"])

    def close(self) -> None:
        if self.enabled:
            self.bar.stop()
