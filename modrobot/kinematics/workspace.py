"""The reachable workspace of a frame, sampled: extent, volume, manipulability, targets.

:func:`sample_workspace` draws configurations uniformly within the joint limits and records
where the frame goes, with Yoshikawa's manipulability there. The numbers it derives are
estimates that converge with the number of samples:

- ``dimension``: how many independent directions the frame can move in (the largest rank
  of its position Jacobian): 3 for an arm, 2 for a SCARA (its height is fixed), ...;
- ``volume`` (dimension 3): occupied cells of a voxel grid times the cell volume, the cell
  edge chosen so that the grid has about one cell per :data:`SAMPLES_PER_CELL` samples;
- ``area`` (dimension 2): the same on a grid in the best-fit plane of the points;
- ``manipulability``: the product of the ``dimension`` largest singular values of the
  position Jacobian [m^dimension], 0 at singularities;
- ``below_floor``: the fraction of the samples that put the frame below the floor the base
  stands on (z < 0 in the base frame); ``above_floor=True`` leaves those samples out.

At most :data:`MAX_SAMPLES` configurations are sampled, in chunks, so memory stays bounded.

:func:`check_targets` tells, by inverse kinematics, whether given points are reachable.
Plots live in :mod:`modrobot.kinematics.plot` (matplotlib is not imported here).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..errors import ConfigurationError

if TYPE_CHECKING:
    from .ik import IKResult
    from .model import Kinematics

SAMPLES = 20000
"""Default number of sampled configurations."""

SAMPLES_PER_CELL = 4
"""Samples per grid cell, on average over the bounding box, for volume and area."""

MAX_SAMPLES = 1_000_000
"""Most configurations one call samples (about 6 s for a 6 DoF arm)."""

FLOOR_Z = 0.0
"""Height of the floor the base stands on, in the base frame [m] (as in ``scene.xml``)."""

_CHUNK = 10_000
"""Configurations whose Jacobians are held at once."""

REACH_TOLERANCE = 1e-6
"""A target is reachable when inverse kinematics gets within this distance of it [m]."""


@dataclass(frozen=True, eq=False)
class Workspace:
    """A sampled reachable workspace of one frame.

    Attributes:
        frame: The frame sampled.
        points: Positions of the frame in the base frame, one row per sample [m].
        manipulability: Manipulability at each sample [m^dimension].
        dimension: Number of independent directions the frame moves in (0 to 3).
        origin: A point on the first joint's axis [m].
        axis: Unit direction of the first joint's axis.
        reach: Largest distance of the frame from the first joint's axis [m] (refined
            beyond the samples, as in the build report).
        volume: Estimated volume of the reachable set [m^3] (0 unless ``dimension`` is 3).
        area: Estimated area of the reachable set [m^2] when ``dimension`` is 2, else 0.
        cell: Edge of the grid cells used for ``volume`` or ``area`` [m].
        below_floor: Fraction of the sampled configurations that put the frame below the
            floor (z < :data:`FLOOR_Z`), whether or not they were kept in ``points``.
        above_floor: Whether the points below the floor were left out.
    """

    frame: str
    points: np.ndarray
    manipulability: np.ndarray
    dimension: int
    origin: np.ndarray
    axis: np.ndarray
    reach: float
    volume: float
    area: float
    cell: float
    below_floor: float = 0.0
    above_floor: bool = False

    @property
    def samples(self) -> int:
        """Number of sampled configurations."""
        return len(self.points)

    @property
    def bbox_min(self) -> np.ndarray:
        """Lower corner of the axis-aligned bounding box of the samples [m]."""
        return np.asarray(self.points.min(axis=0))

    @property
    def bbox_max(self) -> np.ndarray:
        """Upper corner of the axis-aligned bounding box of the samples [m]."""
        return np.asarray(self.points.max(axis=0))

    def summary(self) -> dict[str, Any]:
        """The workspace's numbers as plain data (rounded to 1e-9)."""
        w = self.manipulability
        return {
            "frame": self.frame,
            "samples": self.samples,
            "dimension": self.dimension,
            "reach": _round(self.reach),
            "bbox_min": [_round(v) for v in self.bbox_min],
            "bbox_max": [_round(v) for v in self.bbox_max],
            "volume": _round(self.volume),
            "area": _round(self.area),
            "cell": _round(self.cell),
            "below_floor": _round(self.below_floor),
            "above_floor": self.above_floor,
            "manipulability": {
                "unit": f"m^{self.dimension}",
                "min": _round(float(w.min())),
                "p5": _round(float(np.percentile(w, 5))),
                "median": _round(float(np.median(w))),
                "mean": _round(float(w.mean())),
                "max": _round(float(w.max())),
            },
        }


@dataclass(frozen=True, eq=False)
class TargetCheck:
    """Whether one target position is reachable.

    Attributes:
        target: The target position [m].
        reachable: Inverse kinematics got within :data:`REACH_TOLERANCE` of it.
        distance: Distance from the target to the closest point found [m].
        closest: The closest point found (the target itself, to ``distance``) [m].
        q: The configuration that reaches ``closest``.
    """

    target: np.ndarray
    reachable: bool
    distance: float
    closest: np.ndarray
    q: np.ndarray

    def to_json(self) -> dict[str, Any]:
        """This check as plain data."""
        return {
            "target": self.target.tolist(),
            "reachable": self.reachable,
            "distance": self.distance,
            "closest": self.closest.tolist(),
            "q": self.q.tolist(),
        }


def sample_workspace(
    kin: Kinematics,
    frame: str | None = None,
    samples: int = SAMPLES,
    seed: int = 0,
    *,
    refine_reach: bool = True,
    above_floor: bool = False,
) -> Workspace:
    """Sample the reachable workspace of ``frame`` (default: the first end effector).

    Args:
        kin: The kinematics of the assembly.
        frame: The frame to follow.
        samples: Number of configurations, drawn uniformly within the joint limits
            (continuous joints in [-pi, pi]).
        seed: Random seed; equal seeds give equal workspaces.
        refine_reach: Refine the reach by gradient ascent (as the build report does);
            otherwise it is the largest sampled distance.
        above_floor: Leave out the samples that put the frame below the floor
            (z < :data:`FLOOR_Z`); the volume, area and statistics are those of the rest.

    Raises:
        ConfigurationError: ``samples`` is not an integer from 1 to :data:`MAX_SAMPLES`,
            or ``above_floor`` leaves no sample.
        FrameNotFound: No such frame.
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ConfigurationError(f"samples: expected a positive integer, got {samples!r}")
    if samples > MAX_SAMPLES:
        raise ConfigurationError(f"samples: expected at most {MAX_SAMPLES}, got {samples}")
    name = frame if frame is not None else kin.ee_frames[0]
    fid = kin.frame_id(name)
    rng = np.random.default_rng(seed)
    low = np.where(np.isfinite(kin.lower), kin.lower, -np.pi)
    high = np.where(np.isfinite(kin.upper), kin.upper, np.pi)
    model, data, placements = kin.model, kin.data, kin.data.oMf
    to_pin = (lambda q: q) if kin._identity else kin.to_pinocchio
    frame_jacobian, world = pin.computeFrameJacobian, pin.LOCAL_WORLD_ALIGNED
    n = int(samples)
    points = np.empty((n, 3))
    sv = np.zeros((n, min(3, kin.dof)))  # singular values, descending
    for start in range(0, n, _CHUNK):  # Jacobians in chunks: memory stays bounded
        qs = rng.uniform(low, high, size=(min(_CHUNK, n - start), kin.dof))
        jac_list = []
        for i, q in enumerate(qs):
            jac_list.append(frame_jacobian(model, data, to_pin(q), fid, world))
            points[start + i] = placements[fid].translation  # copied
        if kin.dof:
            jacs = np.array(jac_list).reshape(len(qs), 6, -1)[:, :3]
            if not kin._identity:
                jacs = jacs[:, :, kin._idx_v]
            sv[start : start + len(qs)] = np.linalg.svd(jacs, compute_uv=False)
    below = points[:, 2] < FLOOR_Z
    below_floor = float(below.mean())
    if above_floor:
        if below.all():
            raise ConfigurationError(
                f"above_floor: every one of the {n} samples puts {name} below the floor"
            )
        points, sv = points[~below], sv[~below]
    if kin.dof:
        dimension = int((sv > 1e-9 * max(float(sv.max()), 1e-300)).sum(axis=1).max())
        manip = np.prod(sv[:, :dimension], axis=1) if dimension else np.zeros(len(points))
    else:
        dimension, manip = 0, np.zeros(len(points))
    origin, axis = kin.first_axis()
    radial = _radial(points, origin, axis)
    reach = float(radial.max()) if kin.dof else 0.0
    if refine_reach and kin.dof and name == kin.ee_frames[0]:
        reach = max(reach, estimate_reach(kin))
    volume = area = cell = 0.0
    if dimension == 3:
        volume, cell = _occupied(points, 3)
    elif dimension == 2:
        area, cell = _occupied(_plane_coordinates(points), 2)
    return Workspace(
        frame=name,
        points=points,
        manipulability=np.asarray(manip, dtype=float),
        dimension=dimension,
        origin=origin,
        axis=axis,
        reach=reach,
        volume=volume,
        area=area,
        cell=cell,
        below_floor=below_floor,
        above_floor=above_floor,
    )


def check_targets(
    kin: Kinematics,
    targets: Any,
    frame: str | None = None,
    tol: float = REACH_TOLERANCE,
) -> list[TargetCheck]:
    """Whether each target position is reachable by ``frame``, by inverse kinematics.

    Args:
        kin: The kinematics of the assembly.
        targets: Target positions in the base frame, shape (n, 3) [m].
        frame: The frame that should reach them (default: the first end effector).
        tol: Largest distance at which a target counts as reached [m].

    Raises:
        ConfigurationError: ``targets`` is not a list of 3-vectors of finite numbers.
    """
    try:
        arr = np.asarray(targets, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"targets: expected a list of (x, y, z) positions, got {targets!r}"
        ) from None
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ConfigurationError(
            f"targets: expected a list of (x, y, z) positions, got shape {arr.shape}"
        )
    out = []
    for target in arr:
        result: IKResult = kin.ik(target, frame=frame, tol=min(tol, 1e-9))
        reachable = result.residual <= tol
        out.append(TargetCheck(target, reachable, result.residual, result.position, result.q))
    return out


def estimate_reach(kin: Kinematics, samples: int = 1024, seed: int = 0) -> float:
    """Largest distance of the end effector from the first joint's axis [m].

    Samples ``q`` uniformly within the limits, then refines the best samples by projected
    gradient ascent on the distance (Jacobian-based), so the estimate is tight even for
    long chains.
    """
    if kin.dof == 0:
        return 0.0
    origin, axis = kin.first_axis()
    rng = np.random.default_rng(seed)

    def dist(p: np.ndarray) -> float:
        d = p - origin
        return float(np.linalg.norm(d - d.dot(axis) * axis))

    low = np.where(np.isfinite(kin.lower), kin.lower, -np.pi)
    high = np.where(np.isfinite(kin.upper), kin.upper, np.pi)
    # one draw of every sample: the same numbers as one random_configuration per sample
    qs = [*rng.uniform(low, high, size=(samples, kin.dof)), kin.neutral()]
    points = np.array([kin.position(q) for q in qs]) - origin
    radial = points - np.outer(points @ axis, axis)
    scores = np.sqrt(np.einsum("ij,ij->i", radial, radial))
    best = float(scores.max())
    for i in np.argsort(scores)[-4:]:
        q = qs[int(i)].copy()
        step = 0.2
        p = kin.position(q)  # the position at q, kept with it (not computed again)
        current = dist(p)
        for _ in range(60):
            d = p - origin
            radial = d - d.dot(axis) * axis
            norm = np.linalg.norm(radial)
            if norm < 1e-12:
                break
            grad = kin.jacobian(q)[:3].T @ (radial / norm)
            trial = np.clip(q + step * grad, low, high)
            at_trial = kin.position(trial)
            value = dist(at_trial)
            if value > current:
                q, p, current = trial, at_trial, value
                step *= 1.5
            else:
                step *= 0.5
                if step < 1e-6:
                    break
        best = max(best, current)
    return best


def workspace_summary(kin: Kinematics, samples: int = 1000, seed: int = 0) -> dict[str, Any]:
    """A cheap summary of the workspace of the first end effector (for the build report):
    :meth:`Workspace.summary` of ``samples`` samples, with the reach left out (the report
    has its own)."""
    ws = sample_workspace(kin, samples=samples, seed=seed, refine_reach=False)
    out = ws.summary()
    del out["reach"], out["frame"]
    return out


def _round(value: float) -> float:
    return round(float(value), 9)


def _radial(points: np.ndarray, origin: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Distance of each point from the line through ``origin`` along ``axis``."""
    d = points - origin
    along = d @ axis
    return np.asarray(np.linalg.norm(d - np.outer(along, axis), axis=1))


def _plane_coordinates(points: np.ndarray) -> np.ndarray:
    """The points' coordinates in their best-fit plane (the two main principal axes)."""
    centred = points - points.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    return np.asarray(centred @ vt[:2].T)


def _occupied(coords: np.ndarray, dim: int) -> tuple[float, float]:
    """Measure (volume or area) of the grid cells the points occupy, and the cell edge."""
    lo, hi = coords.min(axis=0), coords.max(axis=0)
    span = np.maximum(hi - lo, 1e-12)
    cells = max(len(coords) / SAMPLES_PER_CELL, 1.0)
    edge = float((np.prod(span) / cells) ** (1.0 / dim))
    edge = max(edge, float(span.max()) / 512)  # at most 512 cells along an axis
    index = np.floor((coords - lo) / edge).astype(np.int64)
    occupied = len(np.unique(index, axis=0))
    return occupied * edge**dim, edge
