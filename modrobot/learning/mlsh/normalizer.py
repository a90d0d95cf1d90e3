"""Running normalizers of observations and returns, in NumPy (no torch: the evaluation
of a run normalizes its observations without loading torch)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

FLOORED_FIELDS = (
    "ee_error",
    "ee_velocity",
    "jacobian",
    "descriptor",
    "frame_error",
    "frame_velocity",
)
"""Observation fields whose entries get a standard deviation floor (:func:`floor_groups`):
the spatial vectors, whose axes are constant on planar arms (``ee_error[z]``,
``jacobian[*][z]``), and the configuration descriptor, constant on a run of one joint
count."""

DESCRIPTOR_STD_MIN = 0.5
"""Smallest standard deviation of a descriptor entry (a joint slot's 0 or 1: the standard
deviation of a fair coin), whatever the configurations seen in training."""


def floor_groups(layout: Any) -> tuple[np.ndarray, np.ndarray]:
    """Where the standard deviation floor of :class:`ObsNormalizer` applies, for an
    observation layout (:class:`~modrobot.learning.envs.layout.ObservationLayout`).

    Returns:
        ``(groups, minimum)``: for each entry, the index of its field among
        :data:`FLOORED_FIELDS` (the entries whose largest standard deviation sets the
        floor) or -1 (no floor); and the floor's absolute minimum (0, or
        :data:`DESCRIPTOR_STD_MIN` on the descriptor).
    """
    groups = np.full(layout.size, -1, dtype=np.int64)
    minimum = np.zeros(layout.size)
    for i, name in enumerate(FLOORED_FIELDS):
        if name in layout:
            groups[layout[name].slice] = i
    if "descriptor" in layout:
        minimum[layout["descriptor"].slice] = DESCRIPTOR_STD_MIN
    return groups, minimum


class RunningMeanStd:
    """Running mean and variance (parallel algorithm of Chan et al.), in float64."""

    def __init__(self, shape: tuple[int, ...] = ()) -> None:
        self.mean = np.zeros(shape)
        self.var = np.ones(shape)
        self.count = 1e-4

    def update(self, batch: np.ndarray) -> None:
        """Fold a batch (first axis = samples) into the statistics."""
        batch = np.asarray(batch, dtype=np.float64)
        n = batch.shape[0]
        if batch.ndim == 1 and n > 0 and np.ndim(self.mean) == 0:
            self._update_scalar(batch, n)  # a reward scale's, every step
            return
        b_mean, b_var = batch.mean(0), batch.var(0)
        delta = b_mean - self.mean
        total = self.count + n
        self.mean = self.mean + delta * n / total
        m2 = self.var * self.count + b_var * n + delta**2 * self.count * n / total
        self.var = m2 / total
        self.count = total

    def _update_scalar(self, batch: np.ndarray, n: int) -> None:
        """:meth:`update` of scalar statistics, in floats: the numbers of ``mean(0)`` and
        ``var(0)`` (their ufuncs, without their wrappers) and of the array arithmetic
        (``delta**2`` is libm's ``pow`` either way, not ``delta * delta``), to the bit, at
        a third of the cost."""
        b_mean = float(np.add.reduce(batch)) / n
        d = batch - b_mean
        b_var = float(np.add.reduce(d * d)) / n
        mean, var, count = float(self.mean), float(self.var), self.count
        delta = b_mean - mean
        total = count + n
        self.mean = np.asarray(mean + delta * n / total)
        self.var = np.asarray((var * count + b_var * n + delta**2 * count * n / total) / total)
        self.count = total

    def state(self) -> dict[str, object]:
        """The statistics, for checkpoints."""
        return {"mean": self.mean.copy(), "var": self.var.copy(), "count": self.count}

    def load(self, state: dict[str, object]) -> None:
        """Restore statistics saved by :meth:`state`."""
        self.mean = np.asarray(state["mean"], dtype=np.float64)
        self.var = np.asarray(state["var"], dtype=np.float64)
        self.count = float(state["count"])  # type: ignore[arg-type]


class ObsNormalizer:
    """Observation normalization: ``clip((obs - mean) / std)``, padded entries kept at 0.

    Statistics of each entry are computed only over the samples where it is real (a
    padded joint slot of a 3 DoF arm does not drag the 4 DoF arm's statistics to zero).

    The standard deviation of an entry cannot collapse where a floor is set
    (``std_floor > 0``): an entry of a spatial vector (``ee_error``, ``ee_velocity``, the
    Jacobian columns) is divided by at least ``std_floor`` times the largest standard
    deviation among its field's entries, a descriptor entry by at least
    :data:`DESCRIPTOR_STD_MIN`. An entry constant in training (``ee_error[z]`` of planar
    arms) thus still normalizes to about 0 there, and stays of the order of the others on
    an arm where it varies (without the floor: std about 2e-5, values in the thousands).
    Statistics saved without a floor load without one (the runs made before it act as they
    did).

    Args:
        size: Observation size.
        clip: Bound of the normalized values (one, or one per entry).
        groups: Entries sharing their statistics (``None``: each its own).
        center: False for the entries scaled but not shifted (``None``: all centred).
        std_floor: Fraction of the largest standard deviation of a floored field that
            each of its entries' standard deviations is kept above (0: no floor).
        floor_groups: Floored field of each entry, -1 for none (:func:`floor_groups`).
        floor_min: Absolute minimum standard deviation of each entry under the floor.
    """

    def __init__(
        self,
        size: int,
        clip: float | np.ndarray = 10.0,
        groups: np.ndarray | None = None,
        center: np.ndarray | None = None,
        std_floor: float = 0.0,
        floor_groups: np.ndarray | None = None,
        floor_min: np.ndarray | None = None,
    ) -> None:
        self.mean = np.zeros(size)
        self.var = np.ones(size)
        self.count = np.full(size, 1e-4)
        self.clip: float | np.ndarray = (
            np.asarray(clip, dtype=np.float64) if isinstance(clip, np.ndarray) else float(clip)
        )
        """Bound of the normalized values: one for all entries, or one per entry."""
        self.groups = None if groups is None else np.asarray(groups, dtype=np.int64)
        """Entries with the same group share their statistics (``None``: each its own)."""
        self.center = None if center is None else np.asarray(center, dtype=bool)
        """False for entries that are scaled by their root mean square but not shifted
        (their sign kept); ``None``: every entry centred."""
        self.std_floor = 0.0
        """Relative standard deviation floor (0: none; see :meth:`set_floor`)."""
        self.floor_groups: np.ndarray | None = None
        self.floor_min: np.ndarray | None = None
        if std_floor > 0:
            if floor_groups is None:
                raise ValueError("std_floor needs floor_groups")
            self.set_floor(std_floor, floor_groups, floor_min)

    def set_floor(
        self, std_floor: float, groups: np.ndarray, minimum: np.ndarray | None = None
    ) -> None:
        """Keep the standard deviations above a floor (see the class docstring); 0 removes
        it."""
        if std_floor <= 0:
            self.std_floor, self.floor_groups, self.floor_min = 0.0, None, None
            return
        self.std_floor = float(std_floor)
        self.floor_groups = np.asarray(groups, dtype=np.int64)
        self.floor_min = (
            np.zeros(self.floor_groups.shape)
            if minimum is None
            else np.asarray(minimum, dtype=np.float64)
        )

    def std(self) -> np.ndarray:
        """The standard deviation each entry is divided by (floored where a floor is set)."""
        var = self.var
        g = self.floor_groups
        if self.std_floor > 0 and g is not None and self.floor_min is not None:
            on = g >= 0
            top = np.zeros(int(g.max()) + 1 if g.size else 0)
            np.maximum.at(top, g[on], np.sqrt(var[on]))
            low = np.where(on, self.std_floor * top[np.maximum(g, 0)], 0.0)
            low = np.where(on, np.maximum(low, self.floor_min), 0.0)
            var = np.maximum(var, low * low)
        return np.sqrt(var + 1e-8)

    def update(self, obs: np.ndarray, mask: np.ndarray) -> None:
        """Fold the real (unmasked) entries of a batch ``obs`` (samples x size) in."""
        obs = np.asarray(obs, dtype=np.float64)
        w = np.asarray(mask, dtype=np.float64)
        n = w.sum(0)
        if self.groups is None:
            safe = np.maximum(n, 1.0)
            b_mean = (obs * w).sum(0) / safe
            b_var = (((obs - b_mean) * w) ** 2).sum(0) / safe
        else:  # pool the sums of each group, then spread them over its entries
            g, size = self.groups, int(self.groups.max()) + 1
            n = np.bincount(g, n, size)[g]
            safe = np.maximum(n, 1.0)
            b_mean = np.bincount(g, (obs * w).sum(0), size)[g] / safe
            b_var = np.bincount(g, (((obs - b_mean) * w) ** 2).sum(0), size)[g] / safe
        if self.center is not None:  # uncentred entries: mean 0, second moment as variance
            b_var = np.where(self.center, b_var, b_var + b_mean * b_mean)
            b_mean = np.where(self.center, b_mean, 0.0)
        total = self.count + n
        delta = b_mean - self.mean
        self.mean = self.mean + delta * n / total
        m2 = self.var * self.count + b_var * n + delta**2 * self.count * n / total
        self.var = m2 / total
        self.count = total

    def __call__(self, obs: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Normalized observations (float32), zero where masked."""
        return _normalize(obs, mask, self.mean, self.std(), self.clip)

    def frozen(self, *, compiled: bool = False) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        """This normalizer as it is now (a rollout's: the statistics do not change during
        it), with the standard deviations computed once: the numbers of :meth:`__call__`.

        Args:
            compiled: Normalize with a compiled kernel
                (:func:`~modrobot.learning.mlsh._forward_kernel.normalize`: numba, loaded
                here; without the GIL), the same numbers to the bit.
        """
        if compiled:
            from ._forward_kernel import normalize as kernel

            mean, std, bound = self.kernel_statistics()

            def compiled_normalize(obs: np.ndarray, mask: np.ndarray) -> np.ndarray:
                out: np.ndarray = kernel(
                    np.ascontiguousarray(obs), np.ascontiguousarray(mask), mean, std, bound
                )
                return out

            return compiled_normalize

        mean, std, clip = self.mean, self.std(), self.clip

        def normalize(obs: np.ndarray, mask: np.ndarray) -> np.ndarray:
            return _normalize(obs, mask, mean, std, clip)

        return normalize

    def kernel_statistics(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(mean, std, clip)`` as the compiled kernels read them (copies, the clip
        bound per feature): :meth:`__call__`'s numbers."""
        mean = self.mean.copy()
        clip = np.broadcast_to(np.asarray(self.clip, dtype=np.float64), mean.shape).copy()
        return mean, self.std().copy(), clip

    def state(self) -> dict[str, object]:
        """The statistics as plain lists, for checkpoints."""
        out: dict[str, object] = {
            "mean": self.mean.tolist(),
            "var": self.var.tolist(),
            "count": self.count.tolist(),
        }
        if self.groups is not None:
            out["groups"] = self.groups.tolist()
        if self.center is not None:
            out["center"] = self.center.tolist()
        if isinstance(self.clip, np.ndarray):
            out["clip"] = self.clip.tolist()
        if self.std_floor > 0 and self.floor_groups is not None and self.floor_min is not None:
            out["std_floor"] = self.std_floor
            out["floor_groups"] = self.floor_groups.tolist()
            out["floor_min"] = self.floor_min.tolist()
        return out

    def load(self, state: dict[str, object]) -> None:
        """Restore statistics saved by :meth:`state`."""
        self.mean = np.asarray(state["mean"], dtype=np.float64)
        self.var = np.asarray(state["var"], dtype=np.float64)
        self.count = np.asarray(state["count"], dtype=np.float64)
        groups, center = state.get("groups"), state.get("center")
        self.groups = None if groups is None else np.asarray(groups, dtype=np.int64)
        self.center = None if center is None else np.asarray(center, dtype=bool)
        if "clip" in state:
            self.clip = np.asarray(state["clip"], dtype=np.float64)
        floor = float(state.get("std_floor", 0.0))  # type: ignore[arg-type]
        if floor > 0:
            self.set_floor(
                floor,
                np.asarray(state["floor_groups"], dtype=np.int64),
                np.asarray(state["floor_min"], dtype=np.float64),
            )
        else:  # statistics saved without a floor: none
            self.set_floor(0.0, np.zeros(0, dtype=np.int64))


def _normalize(
    obs: np.ndarray, mask: np.ndarray, mean: np.ndarray, std: np.ndarray, clip: float | np.ndarray
) -> np.ndarray:
    """``(obs - mean) / std`` clipped to ``clip``, zero where masked, as float32."""
    out = (np.asarray(obs, dtype=np.float64) - mean) / std
    return (np.clip(out, -clip, clip) * mask).astype(np.float32)
