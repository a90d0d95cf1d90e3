"""Segments: a module record compiled into rigid bodies, ready to be chained.

A :class:`Segment` is one module as the fast path composes it: its links lumped into rigid
bodies (body 0 moves with the module's input link, body ``k + 1`` with its joint ``k``,
in an order where parents come first), each body's mass, first moment and second moment
about its origin, every movable joint's placement in its parent body and axis, every
link's frame, and every collision shape, all in the module's own frames. Chaining a
segment onto a parent places only its body 0: the rest is already expressed relative to
the module's own joints. Every number of a segment is a smooth function of the module's
parameters (sums of polynomial or trigonometric terms), so a segment is what
:class:`~modrobot.design.records.Records` fits.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from itertools import pairwise
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import DesignError

if TYPE_CHECKING:
    from .records import ModuleRecord


@dataclass(frozen=True, eq=False)
class Segment:
    """One module compiled into rigid bodies (see the module docstring).

    Attributes:
        module: Module name.
        mass: Mass of each body [kg], shape (nb,).
        first: First moment ``m c`` of each body in its frame [kg m], (nb, 3).
        second: Second moment about each body's origin, in its frame [kg m^2], (nb, 3, 3).
        joint_names: Local names of the movable joints, parents first.
        joint_parent: Each joint's parent body.
        prismatic: Each joint's type (else revolute or continuous).
        placement: Each joint's frame in its parent body's frame, (nj, 4, 4).
        axis: Each joint's unit axis in its frame, (nj, 3).
        frame_names: Local link names.
        frame_body: Each link's body.
        frame_place: Each link frame in its body's frame, (nf, 4, 4).
        shape_body: Each collision shape's body.
        shape_kind: ``box``, ``cylinder`` or ``sphere``.
        shape_link: Local name of the link each shape belongs to.
        shape_dims: Sizes, padded with zeros, (ns, 3) [m].
        shape_place: Each shape's centre in its body's frame, (ns, 4, 4).
    """

    module: str
    mass: np.ndarray
    first: np.ndarray
    second: np.ndarray
    joint_names: tuple[str, ...]
    joint_parent: tuple[int, ...]
    prismatic: tuple[bool, ...]
    placement: np.ndarray
    axis: np.ndarray
    frame_names: tuple[str, ...]
    frame_body: tuple[int, ...]
    frame_place: np.ndarray
    shape_body: tuple[int, ...]
    shape_kind: tuple[str, ...]
    shape_link: tuple[str, ...]
    shape_dims: np.ndarray
    shape_place: np.ndarray

    def structure(self) -> tuple[Any, ...]:
        """Everything but the numbers: segments of one structure can be fitted together."""
        return (
            self.module,
            self.joint_names,
            self.joint_parent,
            self.prismatic,
            self.frame_names,
            self.frame_body,
            self.shape_body,
            self.shape_kind,
            self.shape_link,
        )

    def vector(self) -> np.ndarray:
        """Every number of the segment, in a fixed order."""
        return np.concatenate(
            [
                self.mass,
                self.first.reshape(-1),
                self.second.reshape(-1),
                self.placement[:, :3].reshape(-1),
                self.axis.reshape(-1),
                self.frame_place[:, :3].reshape(-1),
                self.shape_dims.reshape(-1),
                self.shape_place[:, :3].reshape(-1),
            ]
        )

    @property
    def sizes(self) -> tuple[int, int, int, int]:
        """Numbers of bodies, joints, frames and shapes."""
        return len(self.mass), len(self.joint_names), len(self.frame_names), len(self.shape_kind)

    def with_vector(self, y: np.ndarray) -> Segment:
        """A segment of this structure holding the numbers ``y`` (as :meth:`vector`)."""
        nb, nj, nf, ns = self.sizes
        part = [y[a:b] for a, b in _cuts(self.sizes)]
        return Segment(
            self.module,
            part[0].copy(),
            part[1].reshape(nb, 3),
            part[2].reshape(nb, 3, 3),
            self.joint_names,
            self.joint_parent,
            self.prismatic,
            _poses(part[3], nj),
            part[4].reshape(nj, 3),
            self.frame_names,
            self.frame_body,
            _poses(part[5], nf),
            self.shape_body,
            self.shape_kind,
            self.shape_link,
            part[6].reshape(ns, 3),
            _poses(part[7], ns),
        )


@lru_cache(maxsize=4096)
def _cuts(sizes: tuple[int, int, int, int]) -> tuple[tuple[int, int], ...]:
    """Where each block of :meth:`Segment.vector` starts and ends."""
    nb, nj, nf, ns = sizes
    ends = np.cumsum([0, nb, 3 * nb, 9 * nb, 12 * nj, 3 * nj, 12 * nf, 3 * ns, 12 * ns]).tolist()
    return tuple(pairwise(ends))


def _poses(flat: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros((n, 4, 4))
    out[:, :3] = flat.reshape(n, 3, 4)
    out[:, 3, 3] = 1.0
    return out


def moments_moved(
    mass: float, first: np.ndarray, second: np.ndarray, pose: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """First and second moments of a mass distribution moved by ``pose`` (4x4): from its
    own frame into the frame ``pose`` is expressed in (parallel axis theorem about the new
    origin: ``I' = R I R^T + 2 (t . R h) E - (R h t^T + t (R h)^T) + m (|t|^2 E - t t^T)``)."""
    rot, t = pose[:3, :3], pose[:3, 3]
    rh = rot @ first
    td = float(t @ rh)
    tt = float(t @ t)
    out = rot @ second @ rot.T
    out -= rh[:, None] * t[None, :] + t[:, None] * (rh + mass * t)[None, :]
    out[_DIAG] += 2.0 * td + mass * tt
    return rh + mass * t, out


_DIAG = np.diag_indices(3)


def segment_of(record: ModuleRecord) -> Segment:
    """Lump a module record's links into rigid bodies (see :class:`Segment`)."""
    at: dict[str, tuple[int, np.ndarray]] = {record.root: (0, np.eye(4))}
    names: list[str] = []
    parents: list[int] = []
    prismatic: list[bool] = []
    placement: list[np.ndarray] = []
    axis: list[np.ndarray] = []
    pending = list(record.joints)
    while pending:  # parents before children, whatever the document order
        ready = [j for j in pending if j.parent in at]
        if not ready:
            raise DesignError(f"module {record.module!r}: its links do not form a tree")
        for j in ready:
            pending.remove(j)
            body, place = at[j.parent]
            pose = place @ j.origin
            if j.type == "fixed":
                at[j.child] = (body, pose)
                continue
            names.append(j.name)
            parents.append(body)
            prismatic.append(j.type == "prismatic")
            placement.append(pose)
            axis.append(j.axis)
            at[j.child] = (len(names), np.eye(4))
    nb = len(names) + 1
    mass = np.zeros(nb)
    first = np.zeros((nb, 3))
    second = np.zeros((nb, 3, 3))
    s_body, s_kind, s_link, s_dims, s_place = [], [], [], [], []
    for lname, link in record.links.items():
        body, place = at[lname]
        h, i_o = moments_moved(link.mass, link.first, link.second, place)
        mass[body] += link.mass
        first[body] += h
        second[body] += i_o
        for s in link.shapes:
            s_body.append(body)
            s_kind.append(s.kind)
            s_link.append(lname)
            s_dims.append([*s.dims, 0.0, 0.0, 0.0][:3])
            s_place.append(place @ s.placement)
    frames = list(record.links)
    return Segment(
        module=record.module,
        mass=mass,
        first=first,
        second=second,
        joint_names=tuple(names),
        joint_parent=tuple(parents),
        prismatic=tuple(prismatic),
        placement=np.array(placement, dtype=float).reshape(-1, 4, 4),
        axis=np.array(axis, dtype=float).reshape(-1, 3),
        frame_names=tuple(frames),
        frame_body=tuple(at[n][0] for n in frames),
        frame_place=np.array([at[n][1] for n in frames], dtype=float).reshape(-1, 4, 4),
        shape_body=tuple(s_body),
        shape_kind=tuple(s_kind),
        shape_link=tuple(s_link),
        shape_dims=np.array(s_dims, dtype=float).reshape(-1, 3),
        shape_place=np.array(s_place, dtype=float).reshape(-1, 4, 4),
    )
