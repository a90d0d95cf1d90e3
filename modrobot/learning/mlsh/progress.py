"""The training progress bar: a rich bar with a line of live metrics below it."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..._progress import InfoBar

if TYPE_CHECKING:
    from ..results.evaluate import EvalResult


class Progress:
    """A rich progress bar (the bar, iterations done, elapsed time, ETA) with a line of
    live metrics below it, cut to the terminal's width (off when ``enabled`` is false)."""

    def __init__(self, total: int, done: int, enabled: bool, console: Any = None) -> None:
        self.enabled = enabled
        self._bar = InfoBar(
            "train", total, done=done, enabled=enabled, console=console, remaining=True
        )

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
        self._bar.update(row["iteration"], info)

    def close(self) -> None:
        self._bar.close()
