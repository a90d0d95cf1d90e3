"""The link pairs MoveIt need not check for collisions, computed as the MoveIt Setup
Assistant does (``compute_default_collisions.cpp``), with Pinocchio's collision model (coal).

Only links with collision geometry are considered. A pair is disabled, in this order:

1. ``Adjacent``: the links are joined by a joint, or through links without geometry (the
   Setup Assistant's connection graph: a link without geometry joins its neighbours);
2. ``Default``: they are in collision at the home configuration;
3. ``Always``: they are in collision in more than 95 % of 200 random configurations (rounds
   of 200 repeated while a round finds a new pair);
4. ``Never``: they never come closer than ``margin`` over ``samples`` random configurations
   (the Setup Assistant's default sampling density is 10,000).

The Setup Assistant's rule is ``margin`` 0: never in collision in the samples. A pair that
collides only in a small part of the configuration space can then be missed, and MoveIt
would not check it: on HEBI's Daisy, 10,000 samples leave 4 such pairs (found in collision
among 20,000 others), 1,000 leave 14; two-arm robots miss their hands' rare contacts.
With :data:`MARGIN` (5 cm) none is left in either case, on every robot of the tests, at
the price of fewer pairs disabled (Daisy: 160 instead of 209).

Random configurations are uniform within the joint limits (continuous joints in
[-pi, pi]), from a seeded generator: the same robot always gives the same pairs.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ....errors import Ros2Error
from .groups import UrdfTree

if TYPE_CHECKING:
    from ....kinematics.model import Kinematics

SAMPLES = 10_000
"""Random configurations searched for pairs never in collision (the Setup Assistant's)."""

ALWAYS_FRACTION = 0.95
"""A pair in collision in more than this fraction of a round is ``Always`` in collision."""

ROUND = 200
"""Configurations in a round of the search for pairs always in collision."""

MARGIN = 0.05
"""Distance under which two links count as in collision in the search for pairs never in
collision [m] (0: the Setup Assistant's rule)."""

REASONS = ("Adjacent", "Default", "Always", "Never")
"""The reasons a pair is disabled, as the SRDF writes them."""


@dataclass(frozen=True)
class DisabledPair:
    """A pair of links whose collisions MoveIt does not check.

    Attributes:
        link1: A link (the first in URDF order).
        link2: The other link.
        reason: One of :data:`REASONS`.
    """

    link1: str
    link2: str
    reason: str


class CollisionModel:
    """The collision geometry of a URDF in Pinocchio, checked link pair by link pair.

    Args:
        kin: The kinematics of the robot (its Pinocchio model).
        urdf: The URDF text (mesh paths absolute, or ``package://`` under
            ``package_dirs``).
        package_dirs: Folders holding the packages that ``package://`` paths name.
    """

    def __init__(self, kin: Kinematics, urdf: str, package_dirs: Sequence[str] = ()) -> None:
        import pinocchio as pin

        self.kin = kin
        try:
            geom = pin.buildGeomFromUrdfString(
                kin.model, urdf, pin.GeometryType.COLLISION, package_dirs=list(package_dirs)
            )
        except (RuntimeError, ValueError) as e:
            raise Ros2Error(f"Pinocchio cannot read the collision geometry: {e}") from None
        order = {name: i for i, name in enumerate(UrdfTree.parse(urdf).links)}
        owners: dict[str, list[int]] = {}
        for i, obj in enumerate(geom.geometryObjects):
            owners.setdefault(kin.model.frames[obj.parentFrame].name, []).append(i)
        self.links: tuple[str, ...] = tuple(sorted(owners, key=lambda n: order.get(n, -1)))
        """Links with collision geometry, in URDF order."""
        self.pairs: list[tuple[str, str]] = []
        """Every pair of :attr:`links`, first link first in URDF order."""
        index: list[int] = []  # the link pair of each geometry pair
        for a, first in enumerate(self.links):
            for second in self.links[a + 1 :]:
                for i in owners[first]:
                    for j in owners[second]:
                        geom.addCollisionPair(pin.CollisionPair(i, j))
                        index.append(len(self.pairs))
                self.pairs.append((first, second))
        self._geom = geom
        self._data = pin.GeometryData(geom)
        self._index = np.array(index, dtype=int)
        self._active = np.ones(len(self.pairs), dtype=bool)

    def margin(self, distance: float) -> None:
        """Count two geometries closer than ``distance`` [m] as in collision from now on."""
        for request in self._data.collisionRequests:
            request.security_margin = distance

    def only(self, pairs: Iterable[tuple[str, str]] | None) -> None:
        """Check only ``pairs`` from now on (``None``: every pair)."""
        wanted = None if pairs is None else {tuple(sorted(p)) for p in pairs}
        self._active = np.array(
            [wanted is None or tuple(sorted(p)) in wanted for p in self.pairs], dtype=bool
        )
        for k, link_pair in enumerate(self._index):
            if self._active[link_pair]:
                self._data.activateCollisionPair(k)
            else:
                self._data.deactivateCollisionPair(k)

    def colliding(self, q: Any) -> np.ndarray:
        """Whether each pair of :attr:`pairs` is in collision at ``q`` (one value per
        joint); pairs not checked (:meth:`only`) are ``False``."""
        import pinocchio as pin

        kin = self.kin
        pin.computeCollisions(
            kin.model, kin.data, self._geom, self._data, kin.to_pinocchio(q), False
        )
        hit = np.zeros(len(self.pairs), dtype=bool)
        for k, result in enumerate(self._data.collisionResults):
            if result.isCollision():
                hit[self._index[k]] = True
        return hit & self._active


def adjacent_pairs(tree: UrdfTree, with_geometry: Sequence[str]) -> set[tuple[str, str]]:
    """Pairs of links with geometry joined by a joint, or through links without geometry."""
    has = set(with_geometry)
    graph: dict[str, set[str]] = {link: set() for link in tree.links}
    for child, (_, parent) in tree.parent.items():
        graph[child].add(parent)
        graph[parent].add(child)
    changed = True
    while changed:  # a link without geometry joins its neighbours, to a fixed point
        changed = False
        for link, near in graph.items():
            if link in has:
                continue
            for a in near:
                new = near - {a} - graph[a]
                if new:
                    graph[a] |= new
                    changed = True
    return {(a, b) if a < b else (b, a) for a in has for b in graph[a] if b in has and a != b}


def check_search(samples: int, margin: float, seed: int = 0) -> None:
    """Check the settings of the search for pairs never in collision.

    Raises:
        Ros2Error: ``samples`` is not positive, ``margin`` not a finite distance >= 0, or
            ``seed`` negative (NumPy's generators take none).
    """
    if samples < 1:
        raise Ros2Error(f"collision samples: expected a positive number, got {samples}")
    if not margin >= 0.0 or margin == float("inf"):
        raise Ros2Error(f"collision margin: expected a distance >= 0 [m], got {margin}")
    if seed < 0:
        raise Ros2Error(f"collision seed: expected an integer >= 0, got {seed}")


def disabled_pairs(
    kin: Kinematics,
    urdf: str,
    home: Any,
    samples: int = SAMPLES,
    seed: int = 0,
    margin: float = MARGIN,
) -> tuple[DisabledPair, ...]:
    """The link pairs an SRDF disables, and why (see the module's docstring).

    Args:
        kin: The kinematics of the robot.
        urdf: Its URDF (mesh paths absolute).
        home: The home configuration (one value per joint).
        samples: Random configurations searched for pairs never in collision.
        seed: Seed of the random configurations.
        margin: Distance under which two links count as in collision in that search [m].

    Raises:
        Ros2Error: ``samples`` is not positive, ``margin`` is negative, ``seed`` is
            negative, or Pinocchio cannot read the geometry.
    """
    check_search(samples, margin, seed)
    model = CollisionModel(kin, urdf)
    tree = UrdfTree.parse(urdf)
    reason: dict[tuple[str, str], str] = {}
    adjacent = adjacent_pairs(tree, model.links)
    for pair in model.pairs:
        if tuple(sorted(pair)) in adjacent:
            reason[pair] = "Adjacent"
    model.only(p for p in model.pairs if p not in reason)
    for k in np.flatnonzero(model.colliding(home)):
        reason[model.pairs[k]] = "Default"
    rng = np.random.default_rng(seed)
    while True:  # rounds of ROUND samples, until one finds no new pair
        model.only(p for p in model.pairs if p not in reason)
        counts = np.zeros(len(model.pairs), dtype=int)
        for _ in range(ROUND):
            counts += model.colliding(kin.random_configuration(rng))
        found = np.flatnonzero(counts > ALWAYS_FRACTION * ROUND)
        for k in found:
            reason[model.pairs[k]] = "Always"
        if not len(found):
            break
    left = [p for p in model.pairs if p not in reason]
    never = np.ones(len(model.pairs), dtype=bool)
    model.only(left)
    model.margin(margin)
    for _ in range(samples):
        hit = model.colliding(kin.random_configuration(rng))
        if hit.any():
            never &= ~hit
            model.only(p for k, p in enumerate(model.pairs) if never[k] and p not in reason)
    for i, pair in enumerate(model.pairs):
        if pair not in reason and never[i]:
            reason[pair] = "Never"
    return tuple(DisabledPair(a, b, reason[(a, b)]) for a, b in model.pairs if (a, b) in reason)
