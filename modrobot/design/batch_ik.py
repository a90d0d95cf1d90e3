"""Inverse kinematics of a candidate at every goal at once: batched damped least squares.

The search evaluates thousands of candidates, each at up to a few goals from several
seeds. :func:`modrobot.kinematics.ik.solve_ik` solves one target at a time with Pinocchio
calls and restarts (about a millisecond per target, more when it restarts), so the search
uses this lean solver instead: every (goal, seed) pair is one row of a batch, and the
descent runs in one compiled loop over the batch (:mod:`._ik_kernel`, numba: forward
kinematics, Jacobian and damped solve row by row, without NumPy's fixed cost per call on
small arrays), and so do the tool positions of the sampled configurations the seeds are
picked from.

Each row takes Levenberg-Marquardt steps ``dq = J^T (J J^T + lambda I)^-1 e`` on the
weighted error ``e`` (position [m]; orientation ``log(R_goal R^T)`` [rad] times
:data:`ORIENTATION_WEIGHT` when the goal has one), ``lambda = mu |e|^2 + 1e-9`` with a
per-row ``mu`` that grows when a step fails to reduce the error (the step is then undone)
and shrinks when it succeeds. Steps are clipped to :data:`MAX_STEP` and projected onto the
joint limits (revolute joints whose range spans a full turn are wrapped instead). A goal
is done when one of its rows is within its tolerances; a row stops when it has not
improved for :data:`PATIENCE` iterations, or when its squared error fell by less than
:data:`SLOW` over the last :data:`WINDOW` iterations, its best kept (on the search's
6-module arms, nine in ten rows still running after 15 iterations end short of their
goal: they creep towards the closest point of a goal they cannot reach from there).
Seeds: per goal, the sampled configurations (:data:`SAMPLES`, drawn from ``seed``) whose
tool frame is nearest to it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _ik_kernel
from .fastkin import FastChain

ORIENTATION_WEIGHT = 0.5
"""Weight of orientation errors against position errors [m/rad]."""

MAX_STEP = 0.6
"""Largest joint step per iteration [rad or m]."""

MAX_ITERATIONS = 25
"""Iterations per batch. A batch runs until its slowest row stops, so the last
iterations cost their fixed part for a handful of rows: on the benchmark's tasks, a cap
of 20 (from 60) changes no feasibility and no design found."""

PATIENCE = 5
"""Iterations without progress after which a row stops."""

PROGRESS = 1e-3
"""Relative decrease of the squared error that counts as progress."""

WINDOW = 4
"""Iterations over which a row must make :data:`SLOW` progress, or stop."""

SLOW = 0.05
"""Relative decrease of the squared error a row must make every :data:`WINDOW`
iterations (the iterations counted from its batch's start): a row creeping towards the
closest point of a goal it misses stops with its best so far."""

SAMPLES = 48
"""Configurations sampled per candidate to seed the goals."""

SEEDS = 2
"""Rows (seeds) per goal."""

RETRIES = 4
"""Random starts for a goal missed by less than :data:`NEAR` times the reach bound (half
that when its seeds agree on the miss: settled in one minimum, likely the closest point)."""

NEAR = 0.1
"""A miss by less than this fraction of the chain's reach bound is retried."""

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class GoalSet:
    """The goals of a task in the base frame, as arrays.

    Attributes:
        position: Target positions (G, 3) [m].
        rotation: Target rotations (G, 3, 3) (identity where a goal has none).
        oriented: Which goals have an orientation (G,).
        tolerance: Position tolerances (G,) [m].
        angle_tolerance: Orientation tolerances (G,) [rad].
    """

    position: np.ndarray
    rotation: np.ndarray
    oriented: np.ndarray
    tolerance: np.ndarray
    angle_tolerance: np.ndarray

    def __len__(self) -> int:
        return len(self.position)


@dataclass(frozen=True)
class Solutions:
    """The best configuration found per goal and its errors.

    Attributes:
        q: (G, dof) configurations.
        error: (G,) position errors [m].
        angle: (G,) orientation errors [rad] (0 for goals without orientation).
        reached: (G,) within both tolerances.
        others: (G, k, dof) the other seeds' configurations, best first (another IK
            branch, for when the best one collides).
        others_reached: (G, k) which of them are within both tolerances.
    """

    q: np.ndarray
    error: np.ndarray
    angle: np.ndarray
    reached: np.ndarray
    others: np.ndarray | None = None
    others_reached: np.ndarray | None = None


def rotation_error(target: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """``log(target rot^T)`` as rotation vectors (B, 3), in the base frame [rad]."""
    r = target @ np.swapaxes(rot, -1, -2)
    vee = 0.5 * np.stack(
        [r[:, 2, 1] - r[:, 1, 2], r[:, 0, 2] - r[:, 2, 0], r[:, 1, 0] - r[:, 0, 1]], axis=-1
    )
    s = np.linalg.norm(vee, axis=-1)
    c = 0.5 * (r[:, 0, 0] + r[:, 1, 1] + r[:, 2, 2] - 1.0)
    angle = np.arctan2(s, c)
    scale = np.where(s > 1e-12, angle / np.maximum(s, 1e-300), 1.0)
    out = vee * scale[:, None]
    flip = (s < 1e-6) & (c < 0.0)  # a half turn: the axis from R + I
    if flip.any():
        for i in np.nonzero(flip)[0]:
            m = r[i] + np.eye(3)
            col = m[:, int(np.argmax(np.linalg.norm(m, axis=0)))]
            out[i] = np.pi * col / np.linalg.norm(col)
    return np.asarray(out)


class Projector:
    """Joint limits as the solver applies them: clip, or wrap full-turn revolute joints."""

    def __init__(self, chain: FastChain, limits: bool) -> None:
        lo, hi = chain.limits[:, 0].copy(), chain.limits[:, 1].copy()
        revolute = ~np.asarray(chain.prismatic_q, dtype=np.bool_)
        self.wrap = revolute & ((hi - lo >= TWO_PI) | ~np.isfinite(hi - lo))
        self.lo = np.where(np.isfinite(lo), lo, -np.pi)
        self.hi = np.where(np.isfinite(hi), hi, np.pi)
        self.lo_wrap = np.where(np.isfinite(lo), lo, -np.pi)
        self.limited = limits
        if not limits:
            self.wrap = revolute
        # the joints of each kind and their bounds, picked once
        self._wrapped = np.nonzero(self.wrap)[0]
        self._wrap_lo = self.lo_wrap[self._wrapped]
        self._clipped = np.nonzero(~self.wrap)[0] if limits else np.zeros(0, dtype=int)
        self._clip_lo, self._clip_hi = self.lo[self._clipped], self.hi[self._clipped]

    def __call__(self, q: np.ndarray) -> np.ndarray:
        if len(self._wrapped):
            w = self._wrapped
            q[:, w] = self._wrap_lo + np.mod(q[:, w] - self._wrap_lo, TWO_PI)
        if len(self._clipped):
            c = self._clipped
            q[:, c] = np.clip(q[:, c], self._clip_lo, self._clip_hi)
        return q

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The wrapped joints and their lower bounds, the clipped ones and their bounds
        (for the compiled kernel)."""
        ints = (np.ascontiguousarray(a, dtype=np.int64) for a in (self._wrapped, self._clipped))
        wrapped, clipped = ints
        floats = (self._wrap_lo, self._clip_lo, self._clip_hi)
        wrap_lo, clip_lo, clip_hi = (np.ascontiguousarray(a, dtype=np.float64) for a in floats)
        return wrapped, wrap_lo, clipped, clip_lo, clip_hi

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` configurations uniformly within the limits (full turns in [lo, lo + 2 pi])."""
        hi = np.where(self.wrap, self.lo_wrap + TWO_PI, self.hi)
        lo = np.where(self.wrap, self.lo_wrap, self.lo)
        return np.asarray(lo + rng.random((n, len(lo))) * (hi - lo))


def _errors(
    chain: FastChain, q: np.ndarray, goals: GoalSet, rows: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Weighted error vectors (B, m), Jacobians (B, m, dof), position and angle errors."""
    rot, pos = chain.forward(q)
    r_tool, p_tool = chain.tool(rot, pos)
    jac = chain.jacobian(rot, pos, p_tool, linear=not goals.oriented.any())
    e_pos = goals.position[rows] - p_tool
    oriented = goals.oriented[rows]
    if goals.oriented.any():
        e_rot = rotation_error(goals.rotation[rows], r_tool)
        weight = np.where(oriented, ORIENTATION_WEIGHT, 0.0)[:, None]
        e = np.concatenate([e_pos, e_rot * weight], axis=1)
        jac = np.concatenate([jac[:, :3], jac[:, 3:] * weight[:, :, None]], axis=1)
        angle = np.where(oriented, np.linalg.norm(e_rot, axis=1), 0.0)
    else:
        e = e_pos
        angle = np.zeros(len(rows))
    return e, jac, np.linalg.norm(e_pos, axis=1), angle


def solve(
    chain: FastChain,
    goals: GoalSet,
    *,
    seed: int = 0,
    limits: bool = True,
    extra_seeds: np.ndarray | None = None,
) -> Solutions:
    """The best configuration per goal of one candidate (see :func:`solve_many`)."""
    extra = None if extra_seeds is None else extra_seeds[None]
    return solve_many([chain], goals, seed=seed, limits=limits, extra_seeds=extra)[0]


def solve_many(
    chains: Sequence[FastChain],
    goals: GoalSet,
    *,
    seed: int = 0,
    limits: bool = True,
    extra_seeds: np.ndarray | None = None,
) -> list[Solutions]:
    """The best configuration per goal of each candidate, all in one batch (see the
    module docstring).

    Args:
        chains: The candidates' fast models, all of one topology
            (:meth:`FastChain.topology`: bodies, joints, their types and limits; the
            limits and seeds are the first chain's).
        goals: The goals, in the base frame (the same for every candidate).
        seed: Seeds the sampled configurations.
        limits: Keep the joints within their limits.
        extra_seeds: More seeds (C, G, k, dof) tried first (an ordered path's previous
            solution, say).
    """
    n_chains, n_goals, dof = len(chains), len(goals), chains[0].dof
    first = chains[0]
    project = Projector(first, limits)
    if dof == 0:
        out = []
        for chain in chains:
            q0 = np.zeros((n_goals, 0))
            _, _, err, ang = _errors(chain, q0, goals, np.arange(n_goals))
            ok = (err <= goals.tolerance) & (ang <= goals.angle_tolerance)
            out.append(Solutions(q0, err, ang, ok))
        return out
    rng = np.random.default_rng([seed, dof])
    samples = project.sample(rng, SAMPLES)
    # seeds: per candidate and goal, the samples whose tool frame is nearest to the goal
    batch = _Chains.of(chains, np.repeat(np.arange(n_chains), SAMPLES))
    tool_positions: Any = _ik_kernel.tool_positions  # a numba dispatcher
    p_tool = tool_positions(*batch.arguments(), np.tile(samples, (n_chains, 1)))
    p_tool = p_tool.reshape(n_chains, 1, SAMPLES, 3)
    dist = np.linalg.norm(goals.position[None, :, None, :] - p_tool, axis=-1)  # (C, G, N)
    nearest = np.argsort(dist, axis=2)[:, :, :SEEDS]
    seeds = samples[nearest]  # (C, G, S, dof)
    if extra_seeds is not None:
        seeds = np.concatenate([extra_seeds, seeds], axis=2)
    per = seeds.shape[2]
    pairs = n_chains * n_goals
    rows = np.tile(np.repeat(np.arange(n_goals), per), n_chains)  # goal of each row
    descent = batch.at(np.repeat(np.arange(n_chains), n_goals * per))
    q, err, ang = _descend(descent, project, goals, rows, seeds.reshape(-1, dof), per)
    tol, atol = goals.tolerance[rows], goals.angle_tolerance[rows]
    table = np.arange(pairs * per).reshape(pairs, per)  # each pair's rows
    # a near miss is often a local minimum (a limit, a singularity): random starts again
    score = np.maximum(err / tol, ang / atol).reshape(pairs, per)
    reach = np.repeat([c.reach_bound for c in chains], n_goals)
    errs = err.reshape(pairs, per)
    lowest = errs.min(axis=1)
    # seeds that agree on the miss have likely found the closest point: retried only when
    # the miss is small against the reach
    agree = errs.max(axis=1) - lowest <= 1e-4 + 1e-3 * lowest
    agree = np.where(agree, -0.5, 0.0)  # halves the threshold
    near = (score.min(axis=1) > 1.0) & (lowest < NEAR * (1.0 + agree) * reach)
    if near.any():
        again = np.nonzero(near)[0]
        # the same starts for a goal whatever else is in the batch (reproducible results
        # however a search splits its candidates into batches)
        picks = rng.integers(0, SAMPLES, (n_goals, RETRIES))
        starts = samples[picks[again % n_goals]]
        rows2 = np.repeat(again % n_goals, RETRIES)
        chain2 = batch.at(np.repeat(again // n_goals, RETRIES))
        q2, err2, ang2 = _descend(chain2, project, goals, rows2, starts.reshape(-1, dof), RETRIES)
        extra = len(q) + np.arange(len(again) * RETRIES).reshape(len(again), RETRIES)
        q = np.concatenate([q, q2])
        err, ang = np.concatenate([err, err2]), np.concatenate([ang, ang2])
        rows = np.concatenate([rows, rows2])
        wide = np.full((pairs, per + RETRIES), -1)
        wide[:, :per] = table
        wide[again, per:] = extra
        table = wide
    # each pair's rows ranked: the smallest error scaled by its tolerance first
    valid = table >= 0
    safe = np.where(valid, table, 0)
    g_tol, g_atol = goals.tolerance[rows[safe]], goals.angle_tolerance[rows[safe]]
    score = np.where(valid, np.maximum(err[safe] / g_tol, ang[safe] / g_atol), np.inf)
    order = np.argsort(score, axis=1)
    ranked = np.take_along_axis(safe, order, axis=1)
    within = np.take_along_axis(valid & (score <= 1.0), order, axis=1)
    out = []
    for c in range(n_chains):
        goals_c = slice(c * n_goals, (c + 1) * n_goals)
        pick, rest = ranked[goals_c, 0], ranked[goals_c, 1:]
        e_c, a_c = err[pick], ang[pick]
        ok = (e_c <= goals.tolerance) & (a_c <= goals.angle_tolerance)
        out.append(
            Solutions(q[pick].copy(), e_c.copy(), a_c.copy(), ok, q[rest], within[goals_c, 1:])
        )
    return out


def _descend(
    chain: _Chains,
    project: Projector,
    goals: GoalSet,
    rows: np.ndarray,
    start: np.ndarray,
    per: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Levenberg-Marquardt from ``start`` (one row per seed, ``per`` consecutive rows per
    (candidate, goal) pair; ``rows``: the goal of each row) until each pair is done or its
    rows stall. Returns the final configurations, position and angle errors."""
    q, err, ang, _ = _run(chain, project, goals, rows, start, per)
    return q, err, ang


def _run(
    chain: _Chains,
    project: Projector,
    goals: GoalSet,
    rows: np.ndarray,
    start: np.ndarray,
    per: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_descend` in the compiled kernel (:func:`._ik_kernel.descend`), and the
    steps each row took."""
    kernel: Any = _ik_kernel.descend  # a numba dispatcher
    out: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] = kernel(
        *chain.arguments(),
        *_goal_arrays(goals),
        np.ascontiguousarray(rows, dtype=np.int64),
        np.ascontiguousarray(start, dtype=np.float64),
        int(per),
        *project.arrays(),
        int(MAX_ITERATIONS),
        int(PATIENCE),
        float(PROGRESS),
        int(WINDOW),
        float(SLOW),
        float(MAX_STEP),
        float(ORIENTATION_WEIGHT),
    )
    return out


_ROW_ARRAYS = ("_rk0", "_rk1", "_rk2", "_t", "_raxis", "_axis", "_tool_placement")
"""What the kernel reads of each chain (of :attr:`FastChain._ROW_ARRAYS`)."""


@dataclass(frozen=True)
class _Chains:
    """Chains of one topology as the kernel reads them: each row array stacked along a
    leading chain dimension, the chain of each batch row, the topology.

    Attributes:
        arrays: The chains' :data:`_ROW_ARRAYS`, each (C, ...).
        chain_of: The chain of each batch row (B,).
        topology: Parent body, ``q`` index, on the tool's path and prismatic per joint
            (traversal order), the tool's body.
    """

    arrays: tuple[np.ndarray, ...]
    chain_of: np.ndarray
    topology: tuple[Any, ...]

    @classmethod
    def of(cls, chains: Sequence[FastChain], chain_of: np.ndarray) -> _Chains:
        """``chains`` (all of one topology), row ``r`` of a batch on ``chains[chain_of[r]]``."""
        first = chains[0]
        arrays = tuple(
            np.ascontiguousarray(np.stack([getattr(c, name) for c in chains]), dtype=np.float64)
            for name in _ROW_ARRAYS
        )
        topology = (
            np.ascontiguousarray(first._parent, dtype=np.int64),
            np.ascontiguousarray(first._order, dtype=np.int64),
            np.ascontiguousarray(first._on_path, dtype=np.bool_),
            np.ascontiguousarray(first._prismatic, dtype=np.bool_),
            int(first._tool_body),
        )
        return cls(arrays, np.ascontiguousarray(chain_of, dtype=np.int64), topology)

    def at(self, chain_of: np.ndarray) -> _Chains:
        """The same chains, row ``r`` of a batch on chain ``chain_of[r]``."""
        return _Chains(self.arrays, np.ascontiguousarray(chain_of, dtype=np.int64), self.topology)

    def rows(self, index: np.ndarray) -> _Chains:
        """These chains for the rows ``index`` of their batches."""
        return self.at(self.chain_of[index])

    def arguments(self) -> tuple[Any, ...]:
        """The kernel's chain arguments (:func:`._ik_kernel.descend`)."""
        return (*self.arrays, self.chain_of, *self.topology)


def _goal_arrays(goals: GoalSet) -> tuple[Any, ...]:
    """What the kernel reads of a goal set."""
    return (
        np.ascontiguousarray(goals.position, dtype=np.float64),
        np.ascontiguousarray(goals.rotation, dtype=np.float64),
        np.ascontiguousarray(goals.oriented, dtype=np.bool_),
        np.ascontiguousarray(goals.tolerance, dtype=np.float64),
        np.ascontiguousarray(goals.angle_tolerance, dtype=np.float64),
        bool(goals.oriented.any()),
    )


def solve_from(
    chain: FastChain,
    goals: GoalSet,
    starts: np.ndarray,
    *,
    limits: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Every start's solution of one candidate: ``starts`` (G, k, dof) -> configurations
    (G, k, dof) and which of them are within both tolerances (G, k)."""
    n_goals, per, dof = starts.shape
    project = Projector(chain, limits)
    rows = np.repeat(np.arange(n_goals), per)
    batch = _Chains.of([chain], np.zeros(len(rows), dtype=np.int64))
    q, err, ang = _descend(batch, project, goals, rows, starts.reshape(-1, dof), per)
    ok = (err <= goals.tolerance[rows]) & (ang <= goals.angle_tolerance[rows])
    return q.reshape(n_goals, per, dof), ok.reshape(n_goals, per)


def solve_pairs(
    chains: Sequence[FastChain],
    goals: GoalSet,
    goal_of: np.ndarray,
    starts: np.ndarray,
    *,
    limits: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Every start's solution of several (candidate, goal) pairs in one batch: pair ``p``
    is candidate ``chains[p]`` (all of one topology) at goal ``goal_of[p]`` from
    ``starts[p]`` (P, k, dof). Returns the configurations (P, k, dof) and which are within
    both tolerances (P, k): for each pair, what :func:`solve_from` gives it alone."""
    n_pairs, per, dof = starts.shape
    project = Projector(chains[0], limits)
    rows = np.repeat(goal_of, per)
    batch = _Chains.of(chains, np.repeat(np.arange(n_pairs), per))
    q, err, ang = _descend(batch, project, goals, rows, starts.reshape(-1, dof), per)
    ok = (err <= goals.tolerance[rows]) & (ang <= goals.angle_tolerance[rows])
    return q.reshape(n_pairs, per, dof), ok.reshape(n_pairs, per)


_STARTS: dict[tuple[object, ...], np.ndarray] = {}
"""What :func:`random_starts` drew, by its arguments and the chain's joint limits and types
(the only things of the chain it reads)."""


def random_starts(chain: FastChain, n: int, *, seed: int = 0, limits: bool = True) -> np.ndarray:
    """``n`` configurations drawn within the limits from ``seed`` (the same for a given
    seed and number of joints; kept, read-only)."""
    key = (n, seed, limits, chain.limits.tobytes(), chain.prismatic_q.tobytes())
    hit = _STARTS.get(key)
    if hit is None:
        project = Projector(chain, limits)
        hit = project.sample(np.random.default_rng([seed, chain.dof, 2]), n)
        hit.setflags(write=False)
        if len(_STARTS) > 1024:
            _STARTS.clear()
        _STARTS[key] = hit
    return hit
