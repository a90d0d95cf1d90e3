"""Compiled broad phase of the collision margins (:class:`.constraints.Collider`).

:func:`near` runs the bounding-sphere test and then the capsule test
(:mod:`.capsules`) over every configuration's shape pairs and shape-obstacle pairs in one
call, and returns those left for coal with their lower bounds, in the order the NumPy
broad phase gives them (configuration, then pair; the shape pairs before the obstacles).
The formulas are :func:`.capsules.segment_distance`'s, term by term, so the bounds are
its to rounding.
"""

from __future__ import annotations

import math

import numpy as np

from .._compiled import kernel


@kernel()
def near(  # pragma: no cover  (compiled)
    centre: np.ndarray,
    half: np.ndarray,
    which: np.ndarray,
    radius: np.ndarray,
    capsule: np.ndarray,
    pairs: np.ndarray,
    active: np.ndarray,
    within: float,
    obs_centre: np.ndarray,
    obs_radius: np.ndarray,
    obs_half: np.ndarray,
    obs_capsule: np.ndarray,
    obs_within: float,
    slack: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """The (configuration, shape, shape or obstacle) that may be closer than ``within``
    (shape pairs) or ``obs_within`` (obstacles), and a lower bound of each one's signed
    distance.

    Args:
        centre: Shape centres (B, S, 3) in the base frame.
        half: Shapes' capsule half segments (B, S, 3).
        which: Each configuration's candidate (B,).
        radius: Bounding-sphere radii per candidate (C, S).
        capsule: Capsule radii per candidate (C, S).
        pairs: Shape pairs checked (P, 2).
        active: Per candidate, which pairs are checked (C, P).
        within: The shape pairs' threshold [m].
        obs_centre: Obstacle centres (K, 3).
        obs_radius: Their bounding-sphere radii (K,).
        obs_half: Their capsules' half segments (K, 3).
        obs_capsule: Their capsule radii (K,).
        obs_within: The obstacles' threshold [m].
        slack: By how much a capsule bound must clear a threshold to rule a pair out.

    Returns:
        Configurations, pairs (the pair's index; the obstacle's for an obstacle), first
        shapes, second shapes or obstacles, lower bounds (``-inf`` when the capsules'
        segments meet), and how many of them are shape pairs (those come first).
    """
    n_rows, n_shapes = centre.shape[0], centre.shape[1]
    n_pairs, n_obs = pairs.shape[0], obs_centre.shape[0]
    size = n_rows * (n_pairs + n_shapes * n_obs)
    rows = np.empty(size, dtype=np.int64)
    index = np.empty(size, dtype=np.int64)
    firsts = np.empty(size, dtype=np.int64)
    seconds = np.empty(size, dtype=np.int64)
    lows = np.empty(size)
    n = 0
    for b in range(n_rows):
        w = which[b]
        for k in range(n_pairs):
            if not active[w, k]:
                continue
            i, j = pairs[k, 0], pairs[k, 1]
            d0 = centre[b, i, 0] - centre[b, j, 0]
            d1 = centre[b, i, 1] - centre[b, j, 1]
            d2 = centre[b, i, 2] - centre[b, j, 2]
            gap = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - (radius[w, i] + radius[w, j])
            if not gap < within:
                continue
            axes = _segments(centre[b, i], half[b, i], centre[b, j], half[b, j])
            bound = axes - capsule[w, i] - capsule[w, j]
            if bound < within + slack:
                rows[n], index[n], firsts[n], seconds[n] = b, k, i, j
                lows[n] = bound if axes > 1e-9 else -np.inf
                n += 1
    n_pair_rows = n
    for b in range(n_rows):
        w = which[b]
        for a in range(n_shapes):
            for o in range(n_obs):
                d0 = centre[b, a, 0] - obs_centre[o, 0]
                d1 = centre[b, a, 1] - obs_centre[o, 1]
                d2 = centre[b, a, 2] - obs_centre[o, 2]
                gap = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - (radius[w, a] + obs_radius[o])
                if not gap < obs_within:
                    continue
                axes = _segments(centre[b, a], half[b, a], obs_centre[o], obs_half[o])
                bound = axes - capsule[w, a] - obs_capsule[o]
                if bound < obs_within + slack:
                    rows[n], index[n], firsts[n], seconds[n] = b, o, a, o
                    lows[n] = bound if axes > 1e-9 else -np.inf
                    n += 1
    return rows[:n], index[:n], firsts[:n], seconds[:n], lows[:n], n_pair_rows


@kernel()
def place(  # pragma: no cover  (compiled)
    rot: np.ndarray,
    pos: np.ndarray,
    body: np.ndarray,
    rot_local: np.ndarray,
    pos_local: np.ndarray,
    half_local: np.ndarray,
    which: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every shape placed at body poses ``rot`` (B, n + 1, 3, 3), ``pos`` (B, n + 1, 3)
    of candidates ``which`` (B,): its centre (B, S, 3), its capsule's half segment
    (B, S, 3) and its rotation (B, S, 3, 3) in the base frame, from each shape's body
    ``body`` (S,) and its placement in it per candidate (``rot_local`` (C, S, 3, 3),
    ``pos_local`` (C, S, 3), ``half_local`` (C, S, 3))."""
    n_rows, n_shapes = rot.shape[0], body.shape[0]
    centre = np.empty((n_rows, n_shapes, 3))
    half = np.empty((n_rows, n_shapes, 3))
    r_shape = np.empty((n_rows, n_shapes, 3, 3))
    for b in range(n_rows):
        w = which[b]
        for s in range(n_shapes):
            k = body[s]
            r = rot[b, k]
            for i in range(3):
                c = r[i, 0] * pos_local[w, s, 0] + r[i, 1] * pos_local[w, s, 1]
                centre[b, s, i] = pos[b, k, i] + (c + r[i, 2] * pos_local[w, s, 2])
                h = r[i, 0] * half_local[w, s, 0] + r[i, 1] * half_local[w, s, 1]
                half[b, s, i] = h + r[i, 2] * half_local[w, s, 2]
                for j in range(3):
                    r_shape[b, s, i, j] = (
                        r[i, 0] * rot_local[w, s, 0, j]
                        + r[i, 1] * rot_local[w, s, 1, j]
                        + r[i, 2] * rot_local[w, s, 2, j]
                    )
    return centre, half, r_shape


@kernel()
def segment_distances(  # pragma: no cover  (compiled)
    c1: np.ndarray, h1: np.ndarray, c2: np.ndarray, h2: np.ndarray
) -> np.ndarray:
    """:func:`.capsules.segment_distance` of rows (N, 3) of segments, compiled (for tests)."""
    out = np.empty(c1.shape[0])
    for n in range(c1.shape[0]):
        out[n] = _segments(c1[n], h1[n], c2[n], h2[n])
    return out


@kernel(inline="always")
def _segments(  # pragma: no cover  (compiled)
    c1: np.ndarray, h1: np.ndarray, c2: np.ndarray, h2: np.ndarray
) -> float:
    """The distance between segments ``c1 +- h1`` and ``c2 +- h2`` (Ericson's closest
    points of two segments, as :func:`.capsules.segment_distance`)."""
    p10, p11, p12 = c1[0] - h1[0], c1[1] - h1[1], c1[2] - h1[2]
    p20, p21, p22 = c2[0] - h2[0], c2[1] - h2[1], c2[2] - h2[2]
    d10, d11, d12 = 2.0 * h1[0], 2.0 * h1[1], 2.0 * h1[2]
    d20, d21, d22 = 2.0 * h2[0], 2.0 * h2[1], 2.0 * h2[2]
    r0, r1, r2 = p10 - p20, p11 - p21, p12 - p22
    a = d10 * d10 + d11 * d11 + d12 * d12
    e = d20 * d20 + d21 * d21 + d22 * d22
    f = d20 * r0 + d21 * r1 + d22 * r2
    c = d10 * r0 + d11 * r1 + d12 * r2
    b = d10 * d20 + d11 * d21 + d12 * d22
    tiny = 1e-18
    point1, point2 = a <= tiny, e <= tiny
    a_safe = 1.0 if point1 else a
    e_safe = 1.0 if point2 else e
    denom = a * e - b * b
    s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > tiny else 0.0
    t = (b * s + f) / e_safe
    if t < 0.0:
        s = min(max(-c / a_safe, 0.0), 1.0)
    elif t > 1.0:
        s = min(max((b - c) / a_safe, 0.0), 1.0)
    t = min(max(t, 0.0), 1.0)
    if point2:  # one segment a point: the other's parameter from the point alone
        s = min(max(-c / a_safe, 0.0), 1.0)
        t = 0.0
    if point1:
        t = min(max(f / e_safe, 0.0), 1.0)
        s = 0.0
    g0 = p10 + d10 * s - (p20 + d20 * t)
    g1 = p11 + d11 * s - (p21 + d21 * t)
    g2 = p12 + d12 * s - (p22 + d22 * t)
    return math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
