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
  batched in NumPy, leaves only the pairs closer than :data:`CLEARANCE` to coal. The
  margin is the smallest signed distance divided by :data:`CLEARANCE`, at most 1.
- **Torques** (:func:`torque_ratios`): the generalized gravity at each goal pose (as
  Pinocchio's ``computeGeneralizedGravity``) against each joint's effort limit divided by
  the task's margin: margin ``1 - margin * |tau| / effort``, the smallest over the joints.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .fastkin import FastChain
from .task import Obstacle

CLEARANCE = 0.01
"""Distance at which a collision margin reaches 1 [m]."""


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


def _transform(rot: np.ndarray, pos: np.ndarray) -> object:
    import coal

    return coal.Transform3s(np.ascontiguousarray(rot), np.ascontiguousarray(pos))


@dataclass(frozen=True, eq=False)
class PlacedObstacles:
    """A task's obstacles in a robot's base frame, ready for coal: shapes, transforms,
    centres (K, 3) and bounding radii (K,)."""

    geoms: tuple[object, ...]
    transforms: tuple[object, ...]
    centres: np.ndarray
    radii: np.ndarray

    @classmethod
    def of(cls, obstacles: Sequence[Obstacle], base: np.ndarray) -> PlacedObstacles:
        """The obstacles (given in the world) in the frame of a base at ``base`` (4x4)."""
        inv = np.linalg.inv(base)
        poses = [inv @ o.pose for o in obstacles]
        return cls(
            tuple(_coal_shape(o.shape, o.size) for o in obstacles),
            tuple(_transform(p[:3, :3], p[:3, 3]) for p in poses),
            np.array([p[:3, 3] for p in poses]).reshape(-1, 3),
            np.array([_obstacle_radius(o) for o in obstacles], dtype=float),
        )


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
    """Collision margins of one candidate at many configurations.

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
        self.chain = chain
        body, self.kinds, self.dims, place, self.radius, self.links = chain.shape_arrays
        self.body = body
        self.n = len(body)
        self.rot_local = place[:, :3, :3]
        self.pos_local = place[:, :3, 3]
        self._geoms: dict[int, object] = {}
        if not isinstance(obstacles, PlacedObstacles):
            obstacles = PlacedObstacles.of(obstacles, chain.base)
        self.obstacles = obstacles
        self.pairs = np.zeros((0, 2), dtype=int)
        if self_collisions and self.n > 1:
            self.pairs = self_pairs(body, chain.parents)
            self.pairs = self._apart_at_home(home)

    def _apart_at_home(self, home: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
        """The pairs not already in contact at the home configuration (zero, clipped into
        the limits): those that are touch by design (coarse shapes overlapping near a
        joint), as the 'default' pairs MoveIt's setup assistant disables."""
        import coal

        chain = self.chain
        if home is None:
            q = np.clip(np.zeros(chain.dof), chain.limits[:, 0], chain.limits[:, 1])
            home = chain.forward(q[None])
        rot, pos = home
        r_body = rot[0, self.body]
        centre = pos[0, self.body] + (r_body @ self.pos_local[:, :, None])[..., 0]
        i, j = self.pairs[:, 0], self.pairs[:, 1]
        gap = np.linalg.norm(centre[i] - centre[j], axis=1) - self.radius[i] - self.radius[j]
        keep = np.ones(len(self.pairs), dtype=bool)
        req, res = coal.DistanceRequest(), coal.DistanceResult()
        for k in np.nonzero(gap < 0.0)[0].tolist():
            a, c = int(i[k]), int(j[k])
            ta = _transform(r_body[a] @ self.rot_local[a], centre[a])
            tc = _transform(r_body[c] @ self.rot_local[c], centre[c])
            if coal.distance(self.geom(a), ta, self.geom(c), tc, req, res) < 0.0:
                keep[k] = False
        return np.asarray(self.pairs[keep])

    def geom(self, i: int) -> object:
        """The coal shape of shape ``i`` (made on first use)."""
        g = self._geoms.get(i)
        if g is None:
            n = {"box": 3, "cylinder": 2}.get(self.kinds[i], 1)
            g = self._geoms[i] = _coal_shape(self.kinds[i], self.dims[i][:n])
        return g

    def margins(self, rot: np.ndarray, pos: np.ndarray) -> tuple[np.ndarray, list[str]]:
        """The collision margin at each configuration (B,) and, per configuration, what
        comes closest (``"a_link / b_link"``, or ``""``).

        Args:
            rot: Body rotations (B, n + 1, 3, 3) from :meth:`FastChain.forward`.
            pos: Body positions (B, n + 1, 3).
        """
        import coal

        batch = rot.shape[0]
        out = np.ones(batch)
        what = [""] * batch
        if self.n == 0:
            return out, what
        r_body = rot[:, self.body]  # (B, S, 3, 3)
        centre = pos[:, self.body] + (r_body @ self.pos_local[:, :, None])[..., 0]
        best = np.full(batch, np.inf)
        names = self.links
        near_pairs: list[tuple[int, int, int]] = []  # (configuration, shape, shape)
        if len(self.pairs):
            i, j = self.pairs[:, 0], self.pairs[:, 1]
            gap = np.linalg.norm(centre[:, i] - centre[:, j], axis=2)
            gap -= self.radius[i] + self.radius[j]
            for b, k in zip(*np.nonzero(gap < CLEARANCE), strict=True):
                near_pairs.append((int(b), int(i[k]), int(j[k])))
        near_obstacles: list[tuple[int, int, int]] = []  # (configuration, shape, obstacle)
        obs = self.obstacles
        if len(obs.geoms):
            gap = np.linalg.norm(centre[:, :, None, :] - obs.centres[None, None], axis=3)
            gap -= self.radius[None, :, None] + obs.radii[None, None, :]
            for b, a, o in zip(*np.nonzero(gap < CLEARANCE), strict=True):
                near_obstacles.append((int(b), int(a), int(o)))
        if not near_pairs and not near_obstacles:
            return out, what
        req, res = coal.DistanceRequest(), coal.DistanceResult()
        r_shape = r_body @ self.rot_local[None]  # (B, S, 3, 3)
        placed: dict[tuple[int, int], object] = {}  # a shape is in several near pairs

        def place(b: int, i: int) -> object:
            hit = placed.get((b, i))
            if hit is None:
                hit = placed[(b, i)] = _transform(r_shape[b, i], centre[b, i])
            return hit

        for b, a, c in near_pairs:
            d = coal.distance(self.geom(a), place(b, a), self.geom(c), place(b, c), req, res)
            if d < best[b]:
                best[b] = d
                what[b] = f"{names[a]} / {names[c]}" if d < CLEARANCE else ""
        for b, a, o in near_obstacles:
            d = coal.distance(self.geom(a), place(b, a), obs.geoms[o], obs.transforms[o], req, res)
            if d < best[b]:
                best[b] = d
                what[b] = f"{names[a]} / obstacles[{o}]" if d < CLEARANCE else ""
        return np.minimum(1.0, best / CLEARANCE), what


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
