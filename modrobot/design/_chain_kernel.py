"""Compiled kernels of the fast path's chain building (:meth:`.fastkin.FastChain.of`).

:func:`compose` joins one candidate's segments as its module sequence's plan says, in
one call: NumPy's per-call overhead on 4x4 matrices and 3-vectors is most of what the
same loop costs in Python. The arithmetic is the Python loop's, term by term (sums in the
same order), so the numbers are those of a composition in NumPy to rounding.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .._compiled import kernel

if TYPE_CHECKING:
    from .segment import Segment


def pack(seg: Segment) -> np.ndarray:
    """A segment's numbers as :func:`compose` reads them, in one flat array: its body 0's
    first moment and mass (4), then per joint its placement (16 each), axis (3 each),
    distance from its parent body's origin (1 each), its body's first moment and mass
    (4 each), then per link frame its placement (16 each)."""
    nj = len(seg.joint_names)
    norms = np.zeros(nj)
    for k in range(nj):  # as the Python composition's norm (sum of squares in order)
        t = seg.placement[k, :3, 3]
        norms[k] = math.sqrt(float(t[0]) ** 2 + float(t[1]) ** 2 + float(t[2]) ** 2)
    bodies = np.concatenate([seg.first[1:].reshape(-1, 3), seg.mass[1:, None]], axis=1)
    return np.concatenate(
        [
            seg.first[0],
            seg.mass[:1],
            seg.placement.reshape(-1),
            seg.axis.reshape(-1),
            norms,
            bodies.reshape(-1),
            seg.frame_place.reshape(-1),
        ]
    ).astype(float)


ROW = (
    ("_rk0", (3, 3)),
    ("_rk1", (3, 3)),
    ("_rk2", (3, 3)),
    ("_t", (3,)),
    ("_raxis", (3,)),
    ("_axis", (3,)),
    ("_tool_placement", ()),
    ("_body_first", (3,)),
    ("_body_mass", ()),
)
"""A chain's row, in order: each array's name and its shape after its first axis (n
joints for the first six, one 4x4 tool placement, n + 1 bodies for the last two)."""


def row_views(row: np.ndarray, n: int) -> dict[str, np.ndarray]:
    """The arrays of chain rows ``row`` (..., length) of ``n`` joints, as views."""
    layout = _LAYOUTS.get(n)
    if layout is None:
        layout = _LAYOUTS[n] = []
        at = 0
        for name, tail in ROW:
            first = () if name == "_tool_placement" else (n + 1 if name[:6] == "_body_" else n,)
            shape = (4, 4) if name == "_tool_placement" else (*first, *tail)
            size = math.prod(shape)
            layout.append((name, at, at + size, shape))
            at += size
    if row.ndim == 1:
        return {name: row[a:b].reshape(shape) for name, a, b, shape in layout}
    lead = row.shape[:-1]
    return {name: row[..., a:b].reshape(lead + shape) for name, a, b, shape in layout}


_LAYOUTS: dict[int, list[tuple[str, int, int, tuple[int, ...]]]] = {}
"""Where each array of :data:`ROW` is in a chain's row, by number of joints."""


@kernel()
def compose(  # pragma: no cover  (compiled)
    packed: np.ndarray,
    offset: np.ndarray,
    parent: np.ndarray,
    mount_frame: np.ndarray,
    mount_on_input: np.ndarray,
    body_in: np.ndarray,
    starts: np.ndarray,
    from_input: np.ndarray,
    joint_body: np.ndarray,
    travel: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Join M modules' segments (n joints in all).

    Args:
        packed: The segments' numbers (:func:`pack`), one after the other.
        offset: Where each starts in ``packed`` (M,).
        parent: Each module's parent module (M,) (``-1``: the base).
        mount_frame: The parent's link frame it mounts on (M,).
        mount_on_input: Whether that frame is on the parent's input body (M,).
        body_in: Its input body (M,).
        starts: Its first joint (M + 1,): module m's joints are ``starts[m]:starts[m + 1]``.
        from_input: Each joint starts from its module's input frame (n,).
        joint_body: Each joint's parent body (n,).
        travel: Each joint's travel (prismatic: its farthest limit; else 0) (n,) [m].

    Returns:
        The chain's row (:data:`ROW`: per joint its placement's rotation ``R`` (n, 3, 3),
        ``R K`` and ``R K^2`` (Rodrigues; ``K`` the axis' cross-product matrix), its
        placement's translation (n, 3), its axis in its parent body and in its own frame
        (n, 3 each), the tool's placement (4, 4; left to the caller), body first moments
        (n + 1, 3) and masses (n + 1,), one after the other), each joint's placement in
        its parent body (n, 4, 4), each module's input frame in its input body (M, 4, 4)
        and a bound of its distance from the base origin (M,), the same bound of each
        body's origin (n + 1,) and of each joint's (n,).
    """
    n_mod = parent.shape[0]
    n = from_input.shape[0]
    placement = np.zeros((n, 4, 4))
    row = np.zeros(36 * n + 16 + 4 * (n + 1))
    rk0 = row[: 9 * n].reshape((n, 3, 3))
    rk1 = row[9 * n : 18 * n].reshape((n, 3, 3))
    rk2 = row[18 * n : 27 * n].reshape((n, 3, 3))
    t = row[27 * n : 30 * n].reshape((n, 3))
    raxis = row[30 * n : 33 * n].reshape((n, 3))
    axis = row[33 * n : 36 * n].reshape((n, 3))
    firsts = row[36 * n + 16 : 39 * n + 19].reshape((n + 1, 3))
    masses = row[39 * n + 19 :]
    place_in = np.zeros((n_mod, 4, 4))
    reach_in = np.zeros(n_mod)
    body_reach = np.zeros(n + 1)
    joint_reach = np.zeros(n)
    for m in range(n_mod):  # the segments' own bodies first (body 0 of each aside)
        o, nj = offset[m], starts[m + 1] - starts[m]
        for k in range(nj):
            j = starts[m] + k
            p = o + 4 + 16 * k
            for i in range(4):
                for c in range(4):
                    placement[j, i, c] = packed[p + 4 * i + c]
            p = o + 4 + 16 * nj + 3 * k
            for i in range(3):
                axis[j, i] = packed[p + i]
            p = o + 4 + 20 * nj + 4 * k
            for i in range(3):
                firsts[j + 1, i] = packed[p + i]
            masses[j + 1] = packed[p + 3]
    for m in range(n_mod):
        pm = parent[m]
        at = place_in[m]
        if pm < 0:
            for i in range(4):
                at[i, i] = 1.0
        else:
            q = offset[pm] + 4 + 24 * (starts[pm + 1] - starts[pm]) + 16 * mount_frame[m]
            if mount_on_input[m]:
                _mul(place_in[pm], packed[q : q + 16], at)
            else:
                for i in range(4):
                    for c in range(4):
                        at[i, c] = packed[q + 4 * i + c]
        b = body_in[m]
        r_in = body_reach[b] + _norm(at)
        reach_in[m] = r_in
        o = offset[m]
        m0 = packed[o + 3]
        masses[b] += m0
        for i in range(3):
            rf = at[i, 0] * packed[o] + at[i, 1] * packed[o + 1] + at[i, 2] * packed[o + 2]
            firsts[b, i] = firsts[b, i] + rf + m0 * at[i, 3]
        nj = starts[m + 1] - starts[m]
        for k in range(nj):
            j = starts[m] + k
            norm = packed[o + 4 + 19 * nj + k]
            if from_input[j]:  # from the input frame, not the body origin
                p = o + 4 + 16 * k
                _mul(at, packed[p : p + 16], placement[j])
                start = r_in + norm
            else:
                start = body_reach[joint_body[j]] + norm
            joint_reach[j] = start
            body_reach[j + 1] = start + travel[j]
    skew = np.zeros((3, 3))
    for j in range(n):
        a0, a1, a2 = axis[j, 0], axis[j, 1], axis[j, 2]
        skew[0, 1], skew[0, 2], skew[1, 2] = -a2, a1, -a0
        skew[1, 0], skew[2, 0], skew[2, 1] = a2, -a1, a0
        r = placement[j]
        for i in range(3):
            for k in range(3):
                rk1[j, i, k] = r[i, 0] * skew[0, k] + r[i, 1] * skew[1, k] + r[i, 2] * skew[2, k]
            raxis[j, i] = r[i, 0] * a0 + r[i, 1] * a1 + r[i, 2] * a2
        for i in range(3):
            for k in range(3):
                rk2[j, i, k] = (
                    rk1[j, i, 0] * skew[0, k]
                    + rk1[j, i, 1] * skew[1, k]
                    + rk1[j, i, 2] * skew[2, k]
                )
    for j in range(n):
        for i in range(3):
            for k in range(3):
                rk0[j, i, k] = placement[j, i, k]
            t[j, i] = placement[j, i, 3]
    return row, placement, place_in, reach_in, body_reach, joint_reach


@kernel(inline="always")
def _mul(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """``out = a @ b`` for homogeneous 4x4 transforms (last rows 0 0 0 1), ``b`` flat
    (16,), row after row."""
    for i in range(3):
        for k in range(4):
            out[i, k] = (
                a[i, 0] * b[k] + a[i, 1] * b[4 + k] + a[i, 2] * b[8 + k] + a[i, 3] * b[12 + k]
            )
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


@kernel(inline="always")
def _norm(pose: np.ndarray) -> float:  # pragma: no cover
    return math.sqrt(pose[0, 3] ** 2 + pose[1, 3] ** 2 + pose[2, 3] ** 2)
