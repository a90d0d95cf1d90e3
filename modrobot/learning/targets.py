"""Targets of reach tasks: fixed points, or points reachable by construction."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..assembly.kinematics import Kinematics
from ..errors import LearningError

TargetFn = Callable[[np.random.Generator], np.ndarray]


@dataclass(frozen=True)
class FixedTarget:
    """Always the same target position [m], in the base frame."""

    position: tuple[float, float, float]

    def __call__(self, rng: np.random.Generator) -> np.ndarray:
        return np.array(self.position, dtype=float)

    def describe(self) -> str:
        """Short text for tables: the coordinates in mm."""
        return "(" + ", ".join(f"{1000 * v:.1f}" for v in self.position) + ") mm"


class ReachableTarget:
    """A new reachable target each episode: the end effector's position at a uniformly
    random joint configuration within the limits (reachable by construction).

    Args:
        kin: Kinematics of the assembly.
        frame: End-effector frame (default: the first).
    """

    def __init__(self, kin: Kinematics, frame: str | None = None) -> None:
        self.kin = kin
        self.frame = frame

    def __call__(self, rng: np.random.Generator) -> np.ndarray:
        return self.kin.position(self.kin.random_configuration(rng), self.frame)

    def describe(self) -> str:
        """Short text for tables."""
        return "random reachable"

    def __repr__(self) -> str:
        return f"ReachableTarget(frame={self.frame!r})"


def make_target(target: Any, kin: Kinematics, frame: str | None = None) -> TargetFn:
    """A target function from what a user gives.

    Args:
        target: ``None`` or ``"random"`` (reachable by construction, new each episode),
            a sequence of 3 numbers (fixed, metres, base frame), or a callable
            ``rng -> position``.

    Raises:
        LearningError: Anything else.
    """
    if target is None or (isinstance(target, str) and target == "random"):
        return ReachableTarget(kin, frame)
    if callable(target):
        return target
    if isinstance(target, (Sequence, np.ndarray)) and not isinstance(target, str):
        values = np.asarray(target, dtype=float).reshape(-1)
        if values.shape == (3,) and np.all(np.isfinite(values)):
            return FixedTarget((float(values[0]), float(values[1]), float(values[2])))
    raise LearningError(
        f"target: expected 'random', [x, y, z] in metres or a callable, got {target!r}"
    )
