"""A run's ``metrics.csv``: one row per iteration, written by the trainer, read back on
resume and by ``modrobot evaluate``."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

from ..._files import read_bounded, write_atomic
from ...errors import InputFileError, LearningError

METRIC_FIELDS = (
    "iteration",
    "env_steps",
    "wall_s",
    "steps_per_s",
    "phase",
    "sub_lr",
    "train_distance_mm",
    "policy_loss",
    "value_loss",
    "master_loss",
    "clip_fraction",
    "log_std",
    "eval_worst_mm",
    "eval_mean_mm",
)
"""The columns of ``metrics.csv``, in order."""

MAX_METRICS_BYTES = 512 * 10**6
"""Largest metrics.csv read back [bytes]."""


def write_metrics(path: Path, rows: list[dict[str, Any]]) -> None:
    """Write ``rows`` (keys outside :data:`METRIC_FIELDS` ignored), atomically."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=METRIC_FIELDS, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    write_atomic(path, buf.getvalue())


def read_metrics(path: Path) -> list[dict[str, Any]]:
    """The rows of ``path`` as strings by column (none when the file is missing).

    Raises:
        LearningError: The file is too large or not UTF-8 text.
    """
    if not path.exists():
        return []
    try:
        text = read_bounded(path, MAX_METRICS_BYTES, "metrics file").decode("utf-8")
    except InputFileError as e:
        raise LearningError(f"{path}: {e.problem}") from None
    except UnicodeDecodeError:
        raise LearningError(f"{path}: not a metrics file (not UTF-8 text)") from None
    return list(csv.DictReader(io.StringIO(text, newline="")))
