"""Joint frames: per-joint quantities in frames that do not depend on the world axes.

``ReachConfig.joint_frames`` expresses, for every joint, the end effector's Jacobian
column, its error and its velocity in a frame attached to that joint:

- ``z``: the joint's axis (world direction of its rotation or translation axis);
- ``y``: the direction in which the joint moves the end effector, the Jacobian column
  over its length (for a revolute joint, perpendicular to the axis and to the lever
  from the axis to the end effector);
- ``x = y × z``: for a revolute joint, the direction from its axis out to the end
  effector.

A revolute joint's column is then ``(0, r, 0)`` with ``r`` its lever arm, and the error
reads as "along the joint's motion" (``y``), "away from its axis" (``x``) and "along its
axis" (``z``), the same on a planar SCARA and on a spatial arm, however either is turned
in the world. Where the frame is undefined (a prismatic joint, whose column is its axis,
or an end effector on a revolute joint's axis) ``x`` is the world axis least aligned with
``z``, made perpendicular to it, and ``y = z × x``.

Every product here is an elementwise NumPy operation on stacks of 3-vectors, so a row
never depends on the other rows of the stack: :class:`~modrobot.learning.envs.reach.ReachTask`
(one task) and :class:`~modrobot.learning.envs.reach_batch.ReachBatch` (a batch of them)
get the same numbers, to the bit.
"""

from __future__ import annotations

import numpy as np

DEGENERATE = 1e-9
"""Length of a Jacobian column [m/rad] below which a revolute joint's frame falls back to
the world axis least aligned with its axis (the end effector on the axis)."""


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out: np.ndarray = a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]
    return out


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack(
        (
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ),
        axis=-1,
    )


def joint_axes(cdof: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """Each joint's unit axis in the world, (..., dof, 3): the angular part of MuJoCo's
    ``cdof`` (a revolute joint's world axis), else its linear part (a prismatic joint's
    axis: its Jacobian column where it moves the end effector, to the bit, and its axis
    still where it does not, on another branch of a tree, whose column is zero).

    Args:
        cdof: The joints' ``cdof`` rows, (..., dof, 6).
        columns: The joints' Jacobian columns, (..., dof, 3) (their shape only).
    """
    angular = cdof[..., :3]
    revolute = _dot(angular, angular) > 0.0
    out: np.ndarray = np.where(revolute[..., None], angular, cdof[..., 3:])
    return out


def frames(axes: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """Each joint's frame, (..., dof, 3, 3): rows ``x``, ``y``, ``z`` (world vectors).

    Args:
        axes: Unit joint axes, (..., dof, 3) (:func:`joint_axes`).
        columns: The joints' Jacobian columns, (..., dof, 3).
    """
    z = axes
    along = columns - z * _dot(columns, z)[..., None]  # the column's part across the axis
    length = np.sqrt(_dot(along, along))
    ok = length > DEGENERATE
    y = along / np.where(ok, length, 1.0)[..., None]
    # fallback: the world axis least aligned with z, made perpendicular to it
    world = np.eye(3)[np.argmin(np.abs(z), axis=-1)]
    x0 = world - z * _dot(world, z)[..., None]
    x0 = x0 / np.sqrt(_dot(x0, x0))[..., None]
    x = np.where(ok[..., None], _cross(y, z), x0)
    y = np.where(ok[..., None], y, _cross(z, x0))
    return np.stack((x, y, z), axis=-2)


def in_frames(frame: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """``vector`` (..., 3, one per stack entry) in each joint's frame, (..., dof, 3)."""
    v = vector[..., None, None, :]
    out: np.ndarray = (
        frame[..., 0] * v[..., 0] + frame[..., 1] * v[..., 1] + frame[..., 2] * v[..., 2]
    )
    return out


def columns_in_frames(frame: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """Each joint's Jacobian column in its own frame, (..., dof, 3)."""
    c = columns[..., None, :]
    out: np.ndarray = (
        frame[..., 0] * c[..., 0] + frame[..., 1] * c[..., 1] + frame[..., 2] * c[..., 2]
    )
    return out
