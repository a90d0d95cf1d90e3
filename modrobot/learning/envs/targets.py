"""Targets of reach tasks: fixed points, or points reachable by construction."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from ...errors import LearningError
from ...kinematics.model import Kinematics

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
    random joint configuration (reachable by construction).

    Args:
        kin: Kinematics of the assembly.
        frame: End-effector frame (default: the first).
        around_home: Draw the configuration within this distance of the home pose
            [rad or m] (clipped to the limits); ``None``: anywhere within the limits.
    """

    def __init__(
        self, kin: Kinematics, frame: str | None = None, around_home: float | None = None
    ) -> None:
        self.kin = kin
        self.frame = frame
        self.around_home = around_home

    def __call__(self, rng: np.random.Generator) -> np.ndarray:
        if self.around_home is None:
            q = self.kin.random_configuration(rng)
        else:
            home = self.kin.neutral()
            low = np.maximum(self.kin.lower, home - self.around_home)
            high = np.minimum(self.kin.upper, home + self.around_home)
            q = rng.uniform(low, high)
        return self.kin.position(q, self.frame)

    def describe(self) -> str:
        """Short text for tables."""
        if self.around_home is None:
            return "random reachable"
        return f"random reachable within {self.around_home:g} of home"

    def __repr__(self) -> str:
        return f"ReachableTarget(frame={self.frame!r}, around_home={self.around_home!r})"


def make_target(target: Any, kin: Kinematics, frame: str | None = None) -> TargetFn:
    """A target function from what a user gives.

    Args:
        target: ``None`` or ``"random"`` (reachable by construction, new each episode),
            ``{"random_around_home": r}`` (reachable, from joint values within ``r`` of the
            home pose), a sequence of 3 numbers (fixed, metres, base frame), or a callable
            ``rng -> position``.

    Raises:
        LearningError: Anything else.
    """
    kind, value = read_target(target)
    if kind == "random":
        return ReachableTarget(kin, frame, value)
    if kind == "fixed":
        return FixedTarget(value)
    return cast(TargetFn, target)  # a callable


def read_target(target: Any) -> tuple[str, Any]:
    """What ``target`` asks for (see :func:`make_target`), without a robot:
    ``("random", radius or None)``, ``("fixed", (x, y, z))`` or ``("callable", None)``.

    Raises:
        LearningError: It is none of those.
    """
    if target is None or (isinstance(target, str) and target == "random"):
        return "random", None
    if isinstance(target, dict) and set(target) == {"random_around_home"}:
        radius = target["random_around_home"]
        if isinstance(radius, (int, float)) and not isinstance(radius, bool) and radius > 0:
            return "random", float(radius)
    if callable(target):
        return "callable", None
    if isinstance(target, np.ndarray) or (
        isinstance(target, Sequence)
        and not isinstance(target, str)
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in target)
    ):
        values = np.asarray(target, dtype=float).reshape(-1)
        if values.shape == (3,) and np.all(np.isfinite(values)):
            return "fixed", (float(values[0]), float(values[1]), float(values[2]))
    raise LearningError(
        "target: expected 'random', {random_around_home: R}, [x, y, z] in metres or a "
        f"callable, got {target!r}"
    )
