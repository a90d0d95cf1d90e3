"""Inverse kinematics: damped least squares (Levenberg-Marquardt) on Pinocchio's Jacobians.

:func:`solve_ik` moves one frame to a target position, and optionally a target orientation,
by Levenberg-Marquardt steps ``dq = J^T (J J^T + lambda I)^-1 e`` whose damping follows
the error (``lambda = mu (|e|^2 + w)``, after Sugihara 2011): large far from the target,
vanishing near it, so convergence is quadratic at the end and steps stay bounded near
singularities. Steps are projected onto the joint limits (joints already at a limit and
pushed outwards are left out of the step); revolute joints whose range spans a full turn
are wrapped instead of clipped. Only the joints that move the frame take part: the other
branches of a tree keep their values.

An attempt that stalls (a local minimum, a joint limit, or an unreachable target) is
restarted from other seeds: ``q0`` if given, then in turn the sampled configurations
nearest to the target (from a cached set, in different basins) and uniformly random ones.
Restarts stop early once three attempts, random ones among them, settle at the same error
(seven when that error is small, a near miss being often a local minimum by a reachable
target): the target is then taken as unreachable, and the best configuration found is
returned with ``success=False``, its frame position the closest point. Unreachable targets
never raise.

Redundant arms (more joints than constrained coordinates, like the 4 DoF SCARA for a
planar position) are handled by the damped pseudo-inverse; an optional ``posture`` pulls
the solution towards a preferred configuration within the null space of the task.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..errors import ConfigurationError

if TYPE_CHECKING:
    from .model import Kinematics

TOLERANCE = 1e-9
"""Default largest position error of a solution [m]."""

ORIENTATION_TOLERANCE = 1e-9
"""Default largest orientation error of a solution [rad]."""

ORIENTATION_WEIGHT = 0.5
"""Weight of orientation errors against position errors in the cost [m/rad]."""

MAX_COORDINATE = 1e6
"""Largest target coordinate accepted [m]: beyond it a target is a mistake, and its
squared distance would overflow."""

SEED_SAMPLES = 512
"""Configurations sampled once per frame; the nearest to a target seed the first tries."""

_DAMPING_FLOOR = 1e-12
"""Damping bias [m^2]: keeps ``J J^T + lambda I`` regular when the error vanishes."""

_WINDOW = 8
"""Iterations over which an attempt must make progress, or stop."""

_NEAREST = 3
"""Sampled configurations (near the target, in different basins) tried before random ones."""

_AGREE = 2
"""Earlier attempts that must agree with one (at least one of them from a random start) to
declare a target out of reach."""

_NEAR_MISS = 0.1
"""A best error below this fraction of the frame's range of motion is a near miss, often a
local minimum by a reachable target: it takes :data:`_AGREE_NEAR` agreeing attempts."""

_AGREE_NEAR = 6
"""Earlier attempts that must agree with a near miss to declare it out of reach."""

_SETTLE = 1.0 - 1e-9
"""Progress required of an attempt that settles into its minimum (the closest point, when
the target is unreachable)."""


@dataclass(frozen=True, eq=False)
class IKOptions:
    """What to solve for, besides the target and the first guess, and how hard to try.

    The one declaration of :func:`solve_ik`'s and :meth:`Kinematics.ik
    <modrobot.kinematics.model.Kinematics.ik>`'s keyword arguments: both take
    ``options=IKOptions(...)`` and any of these fields as keywords, which override it::

        precise = IKOptions(frame="r_grip_tcp", tol=1e-12)
        kin.ik(goal, home, options=precise, restarts=4)

    Attributes:
        rotation: Target orientation in the base frame (3x3 rotation matrix), or ``None``
            for a position-only target.
        frame: The frame to move (default: the first end effector).
        posture: Preferred configuration for redundant arms: the solution is pulled
            towards it within the null space of the task.
        tol: Largest accepted position error [m].
        rot_tol: Largest accepted orientation error [rad].
        max_iterations: Iterations per attempt.
        restarts: Largest number of restarts from other seeds.
        seed: Random seed (or generator) of the restarts; the result is deterministic for
            a given seed.
    """

    rotation: Any = None
    frame: str | None = None
    posture: Any = None
    tol: float = TOLERANCE
    rot_tol: float = ORIENTATION_TOLERANCE
    max_iterations: int = 60
    restarts: int = 24
    seed: int | np.random.Generator | None = 0

    def with_overrides(self, **overrides: Any) -> IKOptions:
        """These options with some fields replaced (unknown names raise ``TypeError``)."""
        if not overrides:
            return self
        unknown = sorted(set(overrides) - {f.name for f in fields(self)})
        if unknown:
            raise TypeError(f"unexpected keyword argument {unknown[0]!r} (see IKOptions)")
        return replace(self, **overrides)


_DEFAULTS = IKOptions()


@dataclass(frozen=True, eq=False)
class IKResult:
    """The outcome of an inverse-kinematics solve.

    Attributes:
        q: Joint configuration, one value per actuated joint [rad or m]: the solution, or
            the configuration that came closest.
        success: Whether the frame reached the target within the tolerances.
        position: Position of the frame at ``q`` in the base frame [m] (the closest point
            found when the target is unreachable).
        residual: Distance from ``position`` to the target position [m].
        orientation_error: Angle between the frame's and the target's orientation [rad];
            ``None`` when no orientation was asked.
        iterations: Levenberg-Marquardt iterations, over every attempt.
        attempts: Starts tried (1 + restarts).
        frame: The frame that was moved.
        rotation: Orientation of the frame at ``q`` (3x3, base frame).
    """

    q: np.ndarray
    success: bool
    position: np.ndarray
    residual: float
    orientation_error: float | None
    iterations: int
    attempts: int
    frame: str
    rotation: np.ndarray = field(repr=False, default_factory=lambda: np.eye(3))

    def to_json(self) -> dict[str, Any]:
        """This result as plain data."""
        return {
            "frame": self.frame,
            "success": self.success,
            "q": self.q.tolist(),
            "position": self.position.tolist(),
            "residual": self.residual,
            "orientation_error": self.orientation_error,
            "iterations": self.iterations,
            "attempts": self.attempts,
        }


_CHAINS: weakref.WeakKeyDictionary[Kinematics, dict[str, _Chain]] = weakref.WeakKeyDictionary()
"""The chain (and its sampled seeds) of each frame solved for, per :class:`Kinematics`;
an entry goes with its Kinematics (a chain holds no reference back to it)."""


def _chain(kin: Kinematics, frame: str) -> _Chain:
    """The cached chain of ``frame`` in ``kin``, built on first use."""
    chains = _CHAINS.get(kin)
    if chains is None:
        chains = _CHAINS[kin] = {}
    chain = chains.get(frame)
    if chain is None:
        chain = chains[frame] = _Chain(kin, frame)
    return chain


class _Chain:
    """The joints that move one frame, their limits, and sampled seeds (cached per frame).

    It keeps the model and data of its :class:`Kinematics` but not the Kinematics itself,
    so that the weakly keyed cache :data:`_CHAINS` lets both go together."""

    def __init__(self, kin: Kinematics, frame: str) -> None:
        model = kin.model
        self.model = model
        self.data = kin.data
        self.fid = kin.frame_id(frame)
        parent = model.frames[self.fid].parentJoint
        support = set(model.supports[parent]) if parent > 0 else set()
        active = [i for i, n in enumerate(kin.joint_names) if model.getJointId(n) in support]
        self.active = np.array(active, dtype=int)
        self.everything = active == list(range(kin.dof))
        cols = kin._idx_v[self.active]
        self.cols: Any = slice(None) if kin._identity and self.everything else cols
        self.lower = kin.lower[self.active]
        self.upper = kin.upper[self.active]
        revolute = np.array([kin._urdf.joints[i].type != "prismatic" for i in active], bool)
        self.wrap = revolute & np.isfinite(self.lower) & (self.upper - self.lower >= 2 * np.pi)
        self.any_wrap = bool(self.wrap.any())
        self.low = np.where(np.isfinite(self.lower), self.lower, -np.pi)
        self.high = np.where(np.isfinite(self.upper), self.upper, np.pi)
        self._samples: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.extent = 0.0  # largest distance of a sampled position from their mean [m]

    def full(self, base: np.ndarray, x: np.ndarray) -> np.ndarray:
        """The whole configuration: ``base`` with the active joints set to ``x``."""
        if self.everything:
            return x
        q = base.copy()
        q[self.active] = x
        return q

    def limit(self, x: np.ndarray) -> np.ndarray:
        """``x`` within the limits: wrapped by full turns where the range spans one, else
        clipped."""
        if self.any_wrap:
            w = self.wrap
            x[w] = self.lower[w] + np.mod(x[w] - self.lower[w], 2 * np.pi)
        out: np.ndarray = np.minimum(np.maximum(x, self.lower), self.upper)
        return out

    def samples(self, kin: Kinematics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sampled configurations of the active joints, and the frame's pose at each."""
        if self._samples is None:
            rng = np.random.default_rng(12345)
            n = SEED_SAMPLES
            xs = rng.uniform(self.low, self.high, size=(n, len(self.active)))
            ps, rs = np.empty((n, 3)), np.empty((n, 3, 3))
            base = kin.neutral()
            for i in range(n):
                pin.forwardKinematics(
                    self.model, self.data, kin.to_pinocchio(self.full(base, xs[i]))
                )
                placement = pin.updateFramePlacement(self.model, self.data, self.fid)
                ps[i] = placement.translation
                rs[i] = placement.rotation
            self._samples = (xs, ps, rs)
            self.extent = float(np.sqrt(((ps - ps.mean(axis=0)) ** 2).sum(axis=1).max()))
        return self._samples


class _Task:
    """One target for one chain: the error, its Jacobian, the steps (plain state)."""

    def __init__(
        self,
        kin: Kinematics,
        chain: _Chain,
        base: np.ndarray,
        position: np.ndarray,
        rotation: np.ndarray | None,
        tol: float,
        rot_tol: float,
    ) -> None:
        self.kin = kin
        self.chain = chain
        self.base = base
        self.position = position
        self.rotation = rotation
        self.tol2 = tol * tol
        self.rot_tol = rot_tol * ORIENTATION_WEIGHT

    def error(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Task error (3 or 6 values, orientation weighted) and its Jacobian at ``x``."""
        c = self.chain
        jac = pin.computeFrameJacobian(
            c.model,
            c.data,
            self.kin.to_pinocchio(c.full(self.base, x)),
            c.fid,
            pin.LOCAL_WORLD_ALIGNED,
        )
        if jac.ndim == 1:  # Pinocchio returns a vector for a one-joint model
            jac = jac.reshape(6, 1)
        placement = c.data.oMf[c.fid]
        ep = self.position - placement.translation
        if self.rotation is None:
            return ep, jac[:3, c.cols]
        er = pin.log3(self.rotation @ placement.rotation.T) * ORIENTATION_WEIGHT
        out = jac[:, c.cols]
        out[3:] *= ORIENTATION_WEIGHT
        return np.concatenate((ep, er)), out

    def converged(self, e: np.ndarray) -> bool:
        """Whether the error is within the tolerances."""
        if e[0] * e[0] + e[1] * e[1] + e[2] * e[2] > self.tol2:
            return False
        return self.rotation is None or float(np.sqrt(e[3:] @ e[3:])) <= self.rot_tol

    def descend(
        self, x: np.ndarray, max_iterations: int, progress: float = 0.25
    ) -> tuple[np.ndarray, float, bool, bool, int]:
        """One attempt from ``x``.

        It stops on success, at a stationary point (no change of the cost at machine
        precision: settled), or when the cost has not fallen below ``progress`` times its
        value :data:`_WINDOW` iterations before (a local minimum, a limit, an unreachable
        target, or convergence too slow to finish).

        Returns:
            The final ``x``, its cost, success, whether it settled, and the iterations.
        """
        c = self.chain
        lower, upper = c.lower, c.upper
        e, jac = self.error(x)
        cost = float(e @ e)
        history = [cost]
        mu = 1.0
        it = 0
        settled = False
        while it < max_iterations:
            if self.converged(e):
                return x, cost, True, True, it
            it += 1
            lam = mu * (cost + _DAMPING_FLOOR)
            dx = _step(jac, e, lam)
            blocked = ((x <= lower) & (dx < 0)) | ((x >= upper) & (dx > 0))
            if blocked.any() and not blocked.all():  # at a limit and pushed outwards:
                free = ~blocked  # solve again without those joints (projected step)
                dx = np.zeros_like(dx)
                dx[free] = _step(jac[:, free], e, lam)
            trial = c.limit(x + dx)
            e_new, jac_new = self.error(trial)
            cost_new = float(e_new @ e_new)
            if abs(cost - cost_new) <= 1e-13 * cost:  # stationary, at machine precision
                settled = True
                if cost_new < cost:
                    x, e, cost = trial, e_new, cost_new
                break
            if cost_new < cost:
                x, e, jac, cost = trial, e_new, jac_new, cost_new
                mu = max(mu * 0.3, 1e-4)
            else:
                mu *= 8.0
                if mu > 1e8:  # no descent direction: a local minimum
                    settled = True
                    break
            history.append(cost)
            if len(history) > _WINDOW and cost > progress * history[-1 - _WINDOW]:
                break
        return x, cost, self.converged(e), settled, it

    def towards(self, x: np.ndarray, posture: np.ndarray) -> tuple[np.ndarray, int]:
        """Move ``x`` towards ``posture`` within the task's null space, keeping the task:
        null-space steps, each corrected back onto the task, halved until one brings ``x``
        closer to ``posture``; the step shrinks when the pull stops shrinking (the steps
        zig-zag across a curved solution set)."""
        c = self.chain
        e, jac = self.error(x)
        solved = self.converged(e)
        used = 0
        scale, last = 1.0, np.inf
        for _ in range(100):
            pull = posture - x
            held = ((x <= c.lower) & (pull < 0)) | ((x >= c.upper) & (pull > 0))
            free = np.where(held, 0.0, pull)  # joints at a limit are not pulled beyond it
            null = free - np.linalg.pinv(jac, rcond=1e-9) @ (jac @ free)
            size = float(np.sqrt(null @ null))
            if size < 1e-9:
                break
            scale = max(scale * 0.5, 1 / 64) if size > 0.9 * last else min(1.0, scale * 1.5)
            last = size
            alpha, moved = scale, False
            while alpha > 1e-4 and not moved:
                trial, cost, ok, _, more = self.descend(c.limit(x + alpha * null), 10)
                used += more + 1
                closer = float((posture - trial) @ (posture - trial)) < float(pull @ pull)
                moved = closer and (ok or (not solved and cost <= float(e @ e)))
                alpha *= 0.5
            if not moved:
                break
            x = trial
            e, jac = self.error(x)
        return x, used


def solve_ik(
    kin: Kinematics,
    target_position: Any,
    q0: Any = None,
    *,
    options: IKOptions | None = None,
    **overrides: Any,
) -> IKResult:
    """Joint values that put ``frame`` at ``target_position`` (and ``rotation``).

    Args:
        kin: The kinematics of the assembly.
        target_position: Target position in the base frame [m] (3 values), or a 4x4 pose
            (then its rotation is the target orientation, unless ``rotation`` is given).
        q0: First guess (default: the nearest of a set of sampled configurations). Joints
            that do not move ``frame`` keep their value from ``q0`` (default: home).
        options: The frame, orientation, posture, tolerances and budget (default:
            :class:`IKOptions`'s defaults).
        **overrides: Any field of :class:`IKOptions` (``rotation``, ``frame``,
            ``posture``, ``tol``, ``rot_tol``, ``max_iterations``, ``restarts``,
            ``seed``), replacing that of ``options``.

    Raises:
        ConfigurationError: A target, ``q0`` or ``posture`` of the wrong shape or with
            non-finite values, a target coordinate beyond :data:`MAX_COORDINATE`, or a
            tolerance or iteration budget out of range.
        FrameNotFound: No such frame.
        TypeError: A keyword that is not a field of :class:`IKOptions`.
    """
    opts = (options or _DEFAULTS).with_overrides(**overrides)
    rotation, frame, posture = opts.rotation, opts.frame, opts.posture
    tol, rot_tol = opts.tol, opts.rot_tol
    max_iterations, restarts, seed = opts.max_iterations, opts.restarts, opts.seed
    target_p, target_r = _parse_target(target_position, rotation)
    for what, value, low in (("tol", tol, 0.0), ("rot_tol", rot_tol, 0.0)):
        if not (value > low and np.isfinite(value)):
            raise ConfigurationError(f"{what}: expected a positive tolerance, got {value!r}")
    if max_iterations < 1 or restarts < 0:
        raise ConfigurationError(
            f"expected max_iterations >= 1 and restarts >= 0, got {max_iterations}, {restarts}"
        )
    name = frame if frame is not None else kin.ee_frames[0]
    chain = _chain(kin, name)
    base = kin.neutral() if q0 is None else kin._check(q0).copy()
    want = None if posture is None else kin._check(posture)[chain.active]
    task = _Task(kin, chain, base, target_p, target_r, tol, rot_tol)
    if len(chain.active) == 0:
        return _result(task, base[chain.active], name, 0, 1)

    seeds = _first_seeds(task, q0 is not None, want)
    given = int(q0 is not None or want is not None)
    rng: np.random.Generator | None = None
    best_x, best_cost = seeds[0], np.inf
    iterations = attempts = 0
    ends: list[tuple[float, bool]] = []  # final cost of each attempt, random start or not
    for attempt in range(restarts + 1):
        # the given start, then nearest samples and random starts in turn
        k = attempt - given
        if attempt < given or (k % 2 == 0 and given + k // 2 < len(seeds)):
            x0, random = seeds[attempt if attempt < given else given + k // 2], False
        else:
            rng = rng or np.random.default_rng(seed)
            x0, random = rng.uniform(chain.low, chain.high), True
        x, cost, done, settled, used = task.descend(chain.limit(x0.copy()), max_iterations)
        if not (done or settled) and cost <= 1.5 * best_cost:  # a candidate for the best:
            x, cost, done, settled, more = task.descend(x, max_iterations, _SETTLE)
            used += more
        iterations += used
        attempts += 1
        if cost < best_cost:
            best_x, best_cost = x, cost
        if done:
            break
        # attempts from different kinds of start settling at the best error: the target
        # is out of reach (nearest-sample seeds alone are too alike to tell)
        agree = [r for c, r in ends if _same(cost, c)]
        near = best_cost < (_NEAR_MISS * chain.extent) ** 2
        needed = _AGREE_NEAR if near else _AGREE
        if _same(cost, best_cost) and len(agree) >= needed and (random or any(agree)):
            break
        ends.append((cost, random))
    if want is not None:
        best_x, used = task.towards(best_x, want)
        iterations += used
    return _result(task, best_x, name, iterations, attempts)


def _same(a: float, b: float) -> bool:
    """Whether two final costs (squared errors) are equal, to 1e-5 of the error."""
    return bool(abs(a**0.5 - b**0.5) <= 1e-5 * max(a, b) ** 0.5 + 1e-12)


def _step(jac: np.ndarray, e: np.ndarray, lam: float) -> np.ndarray:
    """The damped least-squares step, through the smaller of the two normal systems."""
    m, n = jac.shape
    if n <= m:
        a = jac.T @ jac
        a.flat[:: n + 1] += lam
        return _solve(a, jac.T @ e)
    a = jac @ jac.T
    a.flat[:: m + 1] += lam
    out: np.ndarray = jac.T @ _solve(a, e)
    return out


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a^-1 b`` for a symmetric positive definite ``a``; small sizes without LAPACK's
    call overhead."""
    n = len(b)
    if n == 3:
        (a00, a01, a02), (_, a11, a12), (_, _, a22) = a.tolist()
        b0, b1, b2 = b.tolist()
        c00, c01, c02 = a11 * a22 - a12 * a12, a02 * a12 - a01 * a22, a01 * a12 - a02 * a11
        det = a00 * c00 + a01 * c01 + a02 * c02
        c11, c12 = a00 * a22 - a02 * a02, a01 * a02 - a00 * a12
        c22 = a00 * a11 - a01 * a01
        return np.array(
            (
                (c00 * b0 + c01 * b1 + c02 * b2) / det,
                (c01 * b0 + c11 * b1 + c12 * b2) / det,
                (c02 * b0 + c12 * b1 + c22 * b2) / det,
            )
        )
    if n == 2:
        (a00, a01), (_, a11) = a.tolist()
        b0, b1 = b.tolist()
        det = a00 * a11 - a01 * a01
        return np.array(((a11 * b0 - a01 * b1) / det, (a00 * b1 - a01 * b0) / det))
    out: np.ndarray = b / a[0, 0] if n == 1 else np.linalg.solve(a, b)
    return out


def _first_seeds(task: _Task, given: bool, posture: np.ndarray | None) -> list[np.ndarray]:
    """``q0`` or the posture if given, then the sampled configurations nearest to the target
    (up to :data:`_NEAREST`, skipping any close to an earlier seed: likely the same basin)."""
    chain = task.chain
    seeds: list[np.ndarray] = []
    if given:
        seeds.append(task.base[chain.active])
    elif posture is not None:
        seeds.append(posture.copy())
    xs, ps, rs = chain.samples(task.kin)
    diff = ps - task.position
    d = np.einsum("ij,ij->i", diff, diff)
    if task.rotation is not None:
        # 3 - trace(R_i^T R) is about angle^2 / 2 for small angles
        cos = np.einsum("ijk,jk->i", rs, task.rotation)
        d += 2.0 * ORIENTATION_WEIGHT**2 * (3.0 - cos)
    near = np.argpartition(d, 4 * _NEAREST)[: 4 * _NEAREST]
    picked = 0
    for i in near[np.argsort(d[near])]:
        x = xs[i]
        if all(float(np.abs(x - y).max()) > 0.5 for y in seeds):
            seeds.append(x)
            picked += 1
            if picked == _NEAREST:
                break
    return seeds


def _result(task: _Task, x: np.ndarray, frame: str, iterations: int, attempts: int) -> IKResult:
    chain, kin = task.chain, task.kin
    q = chain.full(task.base, x).copy()
    if chain.everything:
        q = x.copy()
    continuous = ~np.isfinite(kin.lower)
    if continuous.any():
        q[continuous] = np.mod(q[continuous] + np.pi, 2 * np.pi) - np.pi
    pose = kin.fk(q, frame)
    position = pose[:3, 3].copy()
    residual = float(np.sqrt(np.sum((task.position - position) ** 2)))
    rot_err = None
    if task.rotation is not None:
        rot_err = float(np.linalg.norm(pin.log3(task.rotation @ pose[:3, :3].T)))
    success = residual * residual <= task.tol2 and (
        rot_err is None or rot_err * ORIENTATION_WEIGHT <= task.rot_tol
    )
    return IKResult(
        q=q,
        success=bool(success),
        position=position,
        residual=residual,
        orientation_error=rot_err,
        iterations=iterations,
        attempts=attempts,
        frame=frame,
        rotation=pose[:3, :3].copy(),
    )


def _parse_target(target: Any, rotation: Any) -> tuple[np.ndarray, np.ndarray | None]:
    """The target position (3) and rotation (3x3 or ``None``), checked."""
    try:
        arr = np.asarray(target, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"target: expected 3 numbers (x, y, z in m) or a 4x4 pose, got {target!r}"
        ) from None
    rot = None
    if arr.shape == (4, 4):
        arr, rot = arr[:3, 3].copy(), arr[:3, :3].copy()
    elif arr.size == 3:
        arr = arr.reshape(3).copy()
    else:
        raise ConfigurationError(
            f"target: expected 3 numbers (x, y, z in m) or a 4x4 pose, got shape {arr.shape}"
        )
    if rotation is not None:
        try:
            rot = np.asarray(rotation, dtype=float)
        except (TypeError, ValueError):
            raise ConfigurationError(f"rotation: expected a 3x3 matrix, got {rotation!r}") from None
        if rot.shape != (3, 3):
            raise ConfigurationError(f"rotation: expected a 3x3 matrix, got shape {rot.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigurationError(f"target: expected finite values, got {arr.tolist()}")
    if np.abs(arr).max() > MAX_COORDINATE:
        far = float(arr[np.argmax(np.abs(arr))])
        raise ConfigurationError(
            f"target: expected coordinates within ±{MAX_COORDINATE:g} m of the base, got {far:g}"
        )
    if rot is not None:
        if not np.all(np.isfinite(rot)):
            raise ConfigurationError("rotation: expected finite values")
        if np.abs(rot @ rot.T - np.eye(3)).max() > 1e-6 or np.linalg.det(rot) < 0:
            raise ConfigurationError(
                "rotation: expected a rotation matrix (orthonormal, determinant +1)"
            )
        u, _, vt = np.linalg.svd(rot)  # re-orthonormalize to machine precision
        rot = u @ vt
    return arr, rot
