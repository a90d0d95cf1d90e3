"""Capsules that hold collision shapes: a broad phase tighter than bounding spheres.

A capsule (the points within ``radius`` of a segment) holds each shape the fast path
collides: a sphere is one of length zero; a cylinder (radius ``r``, length ``l`` along
its z axis) the capsule of radius ``r`` about its axis from ``-l/2`` to ``l/2``; a box
(full extents ``a >= b >= c``, any order) the capsule about its longest axis, of radius
``sqrt(b^2 + c^2) / 2``. The distance between two capsules, ``|closest points of the
segments| - r1 - r2``, is at most the distance between the shapes they hold: a pair whose
capsules are :data:`~modrobot.design.constraints.CLEARANCE` apart cannot change a
collision margin, and coal need not see it. A long tube's bounding sphere is half its
length in radius; its capsule is its own radius.
"""

from __future__ import annotations

import numpy as np

SLACK = 1e-9
"""Distance [m] by which a capsule bound must clear a threshold to rule a pair out (the
bound's rounding)."""


_OTHERS = np.array([[1, 2], [0, 2], [0, 1]])
"""For a box's longest axis, its other two axes (in order)."""


def capsule_axes(
    kinds: tuple[str, ...], dims: np.ndarray, rot_local: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Each shape's capsule: the half segment from its centre (..., S, 3), in the frame
    the shapes' rotations ``rot_local`` (..., S, 3, 3) are given in, and the radius
    (..., S) [m]; several candidates' shapes at once (leading axes) when they share
    ``kinds``.

    Args:
        kinds: ``box``, ``cylinder`` or ``sphere`` per shape.
        dims: Sizes (..., S, 3): box extents, cylinder (radius, length), sphere (radius,).
    """
    dims = np.asarray(dims, dtype=float)
    kind = np.array(kinds, dtype=object).reshape(-1)
    is_box, is_cyl = kind == "box", kind == "cylinder"
    if not len(kinds):
        return np.zeros((*dims.shape[:-1], 3)), np.zeros(dims.shape[:-1])
    k = np.where(is_box, np.argmax(dims[..., :3], axis=-1), 2)  # the capsule's axis
    longest = np.take_along_axis(dims, k[..., None], axis=-1)[..., 0]
    others = _OTHERS[k]
    b = np.take_along_axis(dims, others[..., :1], axis=-1)[..., 0]
    c = np.take_along_axis(dims, others[..., 1:], axis=-1)[..., 0]
    half = np.where(is_box, 0.5 * longest, np.where(is_cyl, 0.5 * dims[..., 1], 0.0))
    radius = np.where(is_box, 0.5 * np.hypot(b, c), dims[..., 0])
    along = np.take_along_axis(rot_local, k[..., None, None], axis=-1)[..., 0]
    return along * half[..., None], radius


def segment_distance(c1: np.ndarray, h1: np.ndarray, c2: np.ndarray, h2: np.ndarray) -> np.ndarray:
    """Distances (...) between segments ``c1 +- h1`` and ``c2 +- h2`` (arrays (..., 3)):
    Ericson's closest points of two segments (Real-Time Collision Detection, 5.1.9),
    element by element."""
    p1, p2 = c1 - h1, c2 - h2
    d1, d2 = 2.0 * h1, 2.0 * h2
    r = p1 - p2
    a = np.einsum("...i,...i->...", d1, d1)
    e = np.einsum("...i,...i->...", d2, d2)
    f = np.einsum("...i,...i->...", d2, r)
    c = np.einsum("...i,...i->...", d1, r)
    b = np.einsum("...i,...i->...", d1, d2)
    tiny = 1e-18
    point1, point2 = a <= tiny, e <= tiny
    a_safe = np.where(point1, 1.0, a)
    e_safe = np.where(point2, 1.0, e)
    denom = a * e - b * b
    s = np.where(
        denom > tiny, np.clip((b * f - c * e) / np.where(denom > tiny, denom, 1.0), 0, 1), 0
    )
    t = (b * s + f) / e_safe
    low, high = t < 0.0, t > 1.0
    s = np.where(
        low, np.clip(-c / a_safe, 0.0, 1.0), np.where(high, np.clip((b - c) / a_safe, 0.0, 1.0), s)
    )
    t = np.clip(t, 0.0, 1.0)
    # one segment a point: the other's parameter from the point alone
    s = np.where(point2, np.clip(-c / a_safe, 0.0, 1.0), s)
    t = np.where(point2, 0.0, t)
    t = np.where(point1, np.clip(f / e_safe, 0.0, 1.0), t)
    s = np.where(point1, 0.0, s)
    gap = p1 + d1 * s[..., None] - (p2 + d2 * t[..., None])
    return np.asarray(np.sqrt(np.einsum("...i,...i->...", gap, gap)))
