"""The constraints a design must satisfy at its goal poses: collisions and gravity torques.

Margins are normalised so that they compare across constraints: ``>= 0`` is satisfied,
``< 0`` violated, ``1`` comfortably satisfied.

- **Collisions** (:class:`Collider`): the modules' own collision shapes (boxes,
  cylinders, spheres) against the task's obstacles and against each other, at every goal
  pose, with coal (the collision library Pinocchio ships). Shapes on one rigid body, or on
  two bodies joined by one joint (touching at the joint by design), are not checked
  against each other, as MuJoCo does by default; nor are pairs already in contact at the
  home configuration (coarse shapes overlapping near a joint, by design: MoveIt's setup
  assistant disables these 'default' pairs too). A bounding-sphere test of every pair,
  then a capsule test, compiled (:mod:`._collision_kernel`), leaves only the pairs closer
  than :data:`CLEARANCE` to coal. The margin is the smallest signed distance divided by
  :data:`CLEARANCE`, at most 1.
- **Torques** (:func:`torque_ratios`): the generalized gravity at each goal pose (as
  Pinocchio's ``computeGeneralizedGravity``) against each joint's effort limit divided by
  the task's margin: margin ``1 - margin * |tau| / effort``, the smallest over the joints.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _collision_kernel
from .capsules import SLACK, capsule_axes
from .fastkin import FastChain
from .task import Obstacle

CLEARANCE = 0.01
"""Distance at which a collision margin reaches 1 [m]."""

PRUNE = 1e-6
"""Distance [m] by which a pair's lower bound must exceed the smallest distance found so
far for coal not to compute it (coal's own tolerance)."""


def _coal_shape(kind: str, dims: Sequence[float]) -> object:
    import coal

    if kind == "box":
        return coal.Box(float(dims[0]), float(dims[1]), float(dims[2]))
    if kind == "cylinder":
        return coal.Cylinder(float(dims[0]), float(dims[1]))
    return coal.Sphere(float(dims[0]))


def _obstacle_radius(o: Obstacle) -> float:
    if o.shape == "box":
        return 0.5 * float(np.linalg.norm(o.size))
    if o.shape == "cylinder":
        return float(np.hypot(o.size[0], 0.5 * o.size[1]))
    return float(o.size[0])


def _distance(a: object, ta: object, b: object, tb: object, req: object, res: Any) -> float:
    """The signed distance of two placed coal shapes [m]. ``res`` is cleared first: coal
    returns the smallest distance its result has held, so a reused result would report
    the depth of an earlier pair in contact for every pair after it."""
    import coal

    res.clear()
    return float(coal.distance(a, ta, b, tb, req, res))


def _transform(rot: np.ndarray, pos: np.ndarray) -> object:
    import coal

    return coal.Transform3s(np.ascontiguousarray(rot), np.ascontiguousarray(pos))


@dataclass(frozen=True, eq=False)
class PlacedObstacles:
    """A task's obstacles in a robot's base frame, ready for coal: shapes, transforms,
    centres (K, 3), bounding radii (K,), and the capsules that hold them
    (:mod:`~modrobot.design.capsules`): half segments (K, 3) and radii (K,)."""

    geoms: tuple[object, ...]
    transforms: tuple[object, ...]
    centres: np.ndarray
    radii: np.ndarray
    halves: np.ndarray
    capsule_radii: np.ndarray

    @classmethod
    def of(cls, obstacles: Sequence[Obstacle], base: np.ndarray) -> PlacedObstacles:
        """The obstacles (given in the world) in the frame of a base at ``base`` (4x4)."""
        inv = np.linalg.inv(base)
        poses = [inv @ o.pose for o in obstacles]
        dims = np.array([[*o.size, 0.0, 0.0, 0.0][:3] for o in obstacles], dtype=float)
        dims = dims.reshape(-1, 3)
        rots = np.array([p[:3, :3] for p in poses], dtype=float).reshape(-1, 3, 3)
        halves, capsule_radii = capsule_axes(tuple(o.shape for o in obstacles), dims, rots)
        return cls(
            tuple(_coal_shape(o.shape, o.size) for o in obstacles),
            tuple(_transform(p[:3, :3], p[:3, 3]) for p in poses),
            np.array([p[:3, 3] for p in poses]).reshape(-1, 3),
            np.array([_obstacle_radius(o) for o in obstacles], dtype=float),
            halves.reshape(-1, 3),
            capsule_radii,
        )


_NO_OBSTACLES = PlacedObstacles(
    (), (), np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)), np.zeros(0)
)
"""No obstacles (the compiled broad phase on the shape pairs alone)."""

_PAIRS: dict[tuple[bytes, bytes], np.ndarray] = {}
"""Shape pairs checked against each other, per arrangement of shapes on bodies."""


def self_pairs(body: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """The pairs (P, 2) of shapes on bodies neither equal nor joined by one joint."""
    key = (body.tobytes(), parents.tobytes())
    hit = _PAIRS.get(key)
    if hit is None:
        i, j = np.triu_indices(len(body), 1)
        a, b = body[i], body[j]
        keep = (a != b) & (parents[a] != b) & (parents[b] != a)
        hit = np.stack([i[keep], j[keep]], axis=1)
        if len(_PAIRS) > 10_000:
            _PAIRS.clear()
        _PAIRS[key] = hit
    return hit


class Collider:
    """Collision margins of candidates at many configurations: one candidate, or several
    whose shapes sit on the same bodies (:meth:`group`: one module sequence), each row
    of a batch naming its candidate.

    Args:
        chain: The candidate's fast model.
        obstacles: The task's obstacles in the world, or already placed in the chain's
            base frame (:meth:`PlacedObstacles.of`, once per task).
        self_collisions: Check the candidate's links against each other.
        home: Body rotations and positions (1, n + 1, ...) at the home configuration
            (zero, clipped into the limits), if already computed.
    """

    def __init__(
        self,
        chain: FastChain,
        obstacles: Sequence[Obstacle] | PlacedObstacles,
        self_collisions: bool = True,
        home: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        self._setup([chain], obstacles, self_collisions, home)

    @classmethod
    def group(
        cls,
        chains: Sequence[FastChain],
        obstacles: PlacedObstacles,
        self_collisions: bool = True,
        homes: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Collider:
        """One collider of several candidates of one module sequence (their shapes on the
        same bodies): row ``r`` of :meth:`margins` is candidate ``which[r]``, checked as
        its own collider would check it.

        Args:
            homes: Body rotations and positions (C, n + 1, ...) of each at its home
                configuration, if already computed.
        """
        out = object.__new__(cls)
        out._setup(chains, obstacles, self_collisions, homes)
        return out

    def _setup(
        self,
        chains: Sequence[FastChain],
        obstacles: Sequence[Obstacle] | PlacedObstacles,
        self_collisions: bool,
        homes: tuple[np.ndarray, np.ndarray] | None,
    ) -> None:
        chain = chains[0]
        self.chain = chain
        self.chains = list(chains)
        body, self.kinds, self.dims, place, self.radius, self.links = FastChain.shape_stack(chains)
        self.body = body
        self.n = len(body)
        self.rot_local = np.ascontiguousarray(place[:, :, :3, :3])
        self.pos_local = np.ascontiguousarray(place[:, :, :3, 3])
        half_local, self.capsule_radius = capsule_axes(self.kinds, self.dims, self.rot_local)
        self.half_local = np.ascontiguousarray(half_local, dtype=np.float64)
        self._geoms: dict[int, object] = {}  # by candidate and shape
        if not isinstance(obstacles, PlacedObstacles):
            obstacles = PlacedObstacles.of(obstacles, chain.base)
        self.obstacles = obstacles
        self.pairs = np.zeros((0, 2), dtype=int)
        self.active = np.ones((len(chains), 0), dtype=bool)
        if self_collisions and self.n > 1:
            self.pairs = self_pairs(body, chain.parents)
            self.active = np.ones((len(chains), len(self.pairs)), dtype=bool)
            self.active = self._apart_at_home(chains, homes)

    def _apart_at_home(
        self, chains: Sequence[FastChain], homes: tuple[np.ndarray, np.ndarray] | None
    ) -> np.ndarray:
        """Per candidate, which pairs are not already in contact at the home
        configuration (zero, clipped into the limits): those that are touch by design
        (coarse shapes overlapping near a joint), as the 'default' pairs MoveIt's setup
        assistant disables."""
        import coal

        active = self.active.copy()
        if homes is None:
            q = np.clip(np.zeros(self.chain.dof), self.chain.limits[:, 0], self.chain.limits[:, 1])
            per = [c.forward(q[None]) for c in chains]
            homes = (np.concatenate([r for r, _ in per]), np.concatenate([p for _, p in per]))
        which = np.arange(len(chains))
        centre, half, r_shape = self._placed(homes[0], homes[1], which)
        near = self._near_pairs(centre, half, which, 0.0)[:4]
        if not near[0].size:
            return active
        req, res = coal.DistanceRequest(), coal.DistanceResult()
        for b, k, a, c in zip(*(v.tolist() for v in near), strict=True):
            ta = _transform(r_shape[b, a], centre[b, a])
            tc = _transform(r_shape[b, c], centre[b, c])
            if _distance(self.geom(b, a), ta, self.geom(b, c), tc, req, res) < 0.0:
                active[b, k] = False
        return active

    def _placed(
        self, rot: np.ndarray, pos: np.ndarray, which: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Shape centres (B, S, 3), capsule half segments (B, S, 3) and rotations
        (B, S, 3, 3) at body poses ``rot``, ``pos`` of the candidates ``which`` (B,)."""
        out: tuple[np.ndarray, np.ndarray, np.ndarray] = _collision_kernel.place(
            np.ascontiguousarray(rot, dtype=np.float64),
            np.ascontiguousarray(pos, dtype=np.float64),
            self.body,
            self.rot_local,
            self.pos_local,
            self.half_local,
            np.ascontiguousarray(which, dtype=np.int64),
        )
        return out

    def _near_pairs(
        self, centre: np.ndarray, half: np.ndarray, which: np.ndarray, within: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The (row, pair, shape, shape) whose shapes may be closer than ``within``: the
        bounding spheres first, then the capsules of the pairs they leave; and a lower
        bound of each one's signed distance (the capsules' signed distance; ``-inf`` where
        their segments meet)."""
        rows, ks, a, c, low, _ = self._near(centre, half, which, within, None)
        return rows, ks, a, c, low

    def _near(
        self,
        centre: np.ndarray,
        half: np.ndarray,
        which: np.ndarray,
        within: float,
        obstacles: PlacedObstacles | None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        """The compiled broad phase (:func:`._collision_kernel.near`) on the shape pairs
        (closer than ``within``) and the ``obstacles`` (closer than :data:`CLEARANCE`)."""
        obs = _NO_OBSTACLES if obstacles is None else obstacles
        out: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]
        out = _collision_kernel.near(
            centre,
            np.ascontiguousarray(half),
            np.ascontiguousarray(which, dtype=np.int64),
            self.radius,
            self.capsule_radius,
            self.pairs,
            self.active,
            within,
            obs.centres,
            obs.radii,
            obs.halves,
            obs.capsule_radii,
            CLEARANCE,
            SLACK,
        )
        return out

    def geom(self, which: int, i: int) -> object:
        """The coal shape of shape ``i`` of candidate ``which`` (made on first use)."""
        key = which * self.n + i
        g = self._geoms.get(key)
        if g is None:
            n = {"box": 3, "cylinder": 2}.get(self.kinds[i], 1)
            g = self._geoms[key] = _coal_shape(self.kinds[i], self.dims[which, i][:n])
        return g

    def margins(
        self, rot: np.ndarray, pos: np.ndarray, which: np.ndarray | None = None
    ) -> tuple[np.ndarray, list[str]]:
        """The collision margin at each configuration (B,) and, per configuration, what
        comes closest (``"a_link / b_link"``, or ``""``).

        Args:
            rot: Body rotations (B, n + 1, 3, 3) from :meth:`FastChain.forward`.
            pos: Body positions (B, n + 1, 3).
            which: The candidate of each row (B,) (default: the first).
        """
        import coal

        batch = rot.shape[0]
        out = np.ones(batch)
        what = [""] * batch
        if self.n == 0:
            return out, what
        which = np.zeros(batch, dtype=int) if which is None else np.asarray(which, dtype=int)
        centre, half, r_shape = self._placed(rot, pos, which)
        names = self.links
        # the near (configuration, shape, shape or obstacle) and their lower bounds: the
        # pairs first, then the obstacles, each by configuration
        obs = self.obstacles
        row, _, first, second, low, n_pairs = self._near(centre, half, which, CLEARANCE, obs)
        if not len(row):
            return out, what
        req, res = coal.DistanceRequest(), coal.DistanceResult()
        n_shapes, geoms = self.n, self._geoms
        placed: dict[int, object] = {}  # by row and shape: a shape is in several near pairs

        # branch and bound: each configuration's pairs by their lower bound, those whose
        # bound exceeds the smallest distance found so far (by PRUNE) not computed (nor,
        # the bounds rising, any after them); the smallest distance is the same, and a
        # tie goes to the pair first in the order above, as when every pair is computed
        cand = which.tolist()
        order = np.lexsort((low, row))
        by_row = row[order]
        cuts = np.flatnonzero(by_row[1:] != by_row[:-1]) + 1
        starts, ends = [0, *cuts.tolist()], [*cuts.tolist(), len(order)]
        rows_of, ns = by_row.tolist(), order.tolist()
        s1s, s2s, lows = first[order].tolist(), second[order].tolist(), low[order].tolist()
        bests = [np.inf] * batch
        ats = [-1] * batch
        for start, end in zip(starts, ends, strict=True):
            r = rows_of[start]
            w = cand[r]
            best, best_n = np.inf, -1
            for x in range(start, end):
                if lows[x] > best + PRUNE:
                    break
                n, s1, s2 = ns[x], s1s[x], s2s[x]
                at1 = placed.get(k1 := r * n_shapes + s1)
                if at1 is None:
                    at1 = placed[k1] = _transform(r_shape[r, s1], centre[r, s1])
                g1 = geoms.get(w * n_shapes + s1)
                if g1 is None:
                    g1 = self.geom(w, s1)
                if n < n_pairs:
                    other = geoms.get(w * n_shapes + s2)
                    if other is None:
                        other = self.geom(w, s2)
                    where = placed.get(k2 := r * n_shapes + s2)
                    if where is None:
                        where = placed[k2] = _transform(r_shape[r, s2], centre[r, s2])
                else:
                    other, where = obs.geoms[s2], obs.transforms[s2]
                d = _distance(g1, at1, other, where, req, res)
                if d < best or (d == best and n < best_n):
                    best, best_n = d, n
            bests[r], ats[r] = best, best_n
        for r, n in enumerate(ats):
            if n >= 0 and bests[r] < CLEARANCE:
                s1, s2 = int(first[n]), int(second[n])
                other_name = names[s2] if n < n_pairs else f"obstacles[{s2}]"
                what[r] = f"{names[s1]} / {other_name}"
        return np.minimum(1.0, np.array(bests) / CLEARANCE), what


def torque_ratios(
    chain: FastChain, rot: np.ndarray, pos: np.ndarray, gravity: np.ndarray
) -> np.ndarray:
    """``|tau| / effort`` of every joint at each configuration, (B, dof): the gravity
    torque (or force) that holds it against the joint's effort limit."""
    tau = chain.gravity(rot, pos, gravity)
    effort = np.where(chain.effort > 0, chain.effort, np.inf)
    return np.asarray(np.abs(tau) / effort[None, :])


def torque_margin(ratios: np.ndarray, margin: float) -> np.ndarray:
    """The torque margin per configuration: ``1 - margin * max |tau| / effort``."""
    if ratios.shape[1] == 0:
        return np.ones(ratios.shape[0])
    return np.asarray(1.0 - margin * ratios.max(axis=1))
