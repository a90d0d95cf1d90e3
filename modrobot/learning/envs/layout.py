"""Observation layouts: which slice of an observation vector is which quantity."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Field:
    """One named part of an observation.

    Attributes:
        name: ``q``, ``qdot``, ``ctrl``, ``ee_error``, ``ee_velocity``, the joint
            features (``jacobian``, ``error_gradient``, ``servo_error``, ``ik_step``),
            ``descriptor``.
        start: First index in the observation.
        labels: One label per entry (``q[j1_joint]``, ``ee_error[x]``, ``q[pad3]``).
        unit: Unit of the entries.
        description: What the entries are.
    """

    name: str
    start: int
    labels: tuple[str, ...]
    unit: str
    description: str

    @property
    def size(self) -> int:
        """Number of entries."""
        return len(self.labels)

    @property
    def slice(self) -> slice:
        """The slice of the observation vector."""
        return slice(self.start, self.start + self.size)


@dataclass(frozen=True)
class ObservationLayout:
    """The fields of an observation vector, in order.

    Example::

        layout = env.layout
        obs[layout["ee_error"].slice]     # end effector minus target [m]
        layout.labels[5]                  # "qdot[j2_joint]"
    """

    fields: tuple[Field, ...]

    @classmethod
    def build(cls, parts: Sequence[tuple[str, Sequence[str], str, str]]) -> ObservationLayout:
        """A layout from ``(name, labels, unit, description)`` parts, laid out in order."""
        start = 0
        fields = []
        for name, labels, unit, description in parts:
            fields.append(Field(name, start, tuple(labels), unit, description))
            start += len(labels)
        return cls(tuple(fields))

    @property
    def size(self) -> int:
        """Length of the observation vector."""
        return sum(f.size for f in self.fields)

    @property
    def labels(self) -> tuple[str, ...]:
        """The label of every entry."""
        return tuple(label for f in self.fields for label in f.labels)

    def __getitem__(self, name: str) -> Field:
        for f in self.fields:
            if f.name == name:
                return f
        raise KeyError(f"no field {name!r} (fields: {', '.join(f.name for f in self.fields)})")

    def __contains__(self, name: object) -> bool:
        return any(f.name == name for f in self.fields)

    def split(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """The observation as a dict of named parts."""
        return {f.name: obs[..., f.slice] for f in self.fields}

    def markdown(self) -> str:
        """The layout as a Markdown table (index range, field, entries, unit)."""
        rows = ["| indices | field | entries | unit | meaning |", "| --- | --- | --- | --- | --- |"]
        for f in self.fields:
            span = f"{f.start}" if f.size == 1 else f"{f.start}-{f.start + f.size - 1}"
            rows.append(
                f"| {span} | `{f.name}` | {', '.join(f.labels)} | {f.unit} | {f.description} |"
            )
        return "\n".join(rows)


def observation_parts(
    joints: Sequence[str],
    joint_features: bool = False,
    padded: bool = False,
    joint_frames: bool = False,
) -> list[tuple[str, list[str], str, str]]:
    """Layout parts of a reach observation for joints (or joint slots) labelled ``joints``:
    ``q``, ``qdot``, ``ctrl``, ``ee_error``, ``ee_velocity``, then the joint features when
    ``joint_features`` (in joint frames with ``joint_frames``). ``padded``: the joint
    entries are padded slots (a task set)."""
    xyz = ("x", "y", "z")
    parts = [
        (
            "q",
            [f"q[{j}]" for j in joints],
            "rad or m",
            "joint positions (padded)" if padded else "joint positions",
        ),
        ("qdot", [f"qdot[{j}]" for j in joints], "rad/s or m/s", "joint velocities"),
        ("ctrl", [f"ctrl[{j}]" for j in joints], "rad or m", "position servo targets"),
        ("ee_error", [f"ee_error[{a}]" for a in xyz], "m", "end effector minus target"),
        ("ee_velocity", [f"ee_velocity[{a}]" for a in xyz], "m/s", "end-effector linear velocity"),
    ]
    if joint_features:
        parts += joint_feature_parts(joints, joint_frames)
    return parts


def joint_feature_parts(
    joints: Sequence[str], joint_frames: bool = False
) -> list[tuple[str, list[str], str, str]]:
    """Layout parts of the per-joint features (``ReachConfig.joint_features``), for joints
    (or joint slots) labelled ``joints``; ``joint_frames``: the Jacobian columns in joint
    frames, and the error and velocity in them (:mod:`~modrobot.learning.envs.frames`)."""
    parts = [
        (
            "jacobian",
            [f"jacobian[{j}][{a}]" for j in joints for a in "xyz"],
            "m/rad or 1",
            "end-effector linear Jacobian, column by column (joint by joint)"
            + (", each in its joint's frame" if joint_frames else ""),
        ),
        (
            "error_gradient",
            [f"error_gradient[{j}]" for j in joints],
            "m²/rad or m",
            "Jacobian column dotted with the end-effector error",
        ),
        (
            "servo_error",
            [f"servo_error[{j}]" for j in joints],
            "rad or m",
            "servo target minus joint position",
        ),
        (
            "ik_step",
            [f"ik_step[{j}]" for j in joints],
            "rad or m",
            "damped least-squares joint step onto the target",
        ),
    ]
    if joint_frames:
        parts += [
            (
                "frame_error",
                [f"frame_error[{j}][{a}]" for j in joints for a in "xyz"],
                "m",
                "end effector minus target, in each joint's frame",
            ),
            (
                "frame_velocity",
                [f"frame_velocity[{j}][{a}]" for j in joints for a in "xyz"],
                "m/s",
                "end-effector linear velocity, in each joint's frame",
            ),
        ]
    return parts
