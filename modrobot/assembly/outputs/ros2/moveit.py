"""MoveIt's configuration in a ROS 2 package, as the MoveIt Setup Assistant writes it:
the SRDF (``config/<name>.srdf``: a fixed virtual joint to ``world``, the planning groups
(an arm chain per branch, a group per end effector), a ``home`` state of each group with
joints, the end effectors, and the link pairs whose collisions need not be checked),
``config/joint_limits.yaml`` (position and velocity limits from the modules, acceleration
limits, the scaling factors) and ``config/kinematics.yaml`` (KDL for each arm, position
only below 6 joints).

The SRDF names the links and joints without prefix (``prefix`` empty, as the launch files
expand the description). The modules give no acceleration limits, and MoveIt 2's time
parameterization on Jazzy refuses to time a plan without them (``No acceleration limit was
defined for joint``; Humble's falls back to a default): ``joint_limits.yaml`` gives each
joint the acceleration that reaches its velocity limit in :data:`ACCELERATION_TIME`,
scaled by the default factor as the velocity is.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import yaml
from lxml import etree as ET

from ....modules.parameters import format_float
from .collisions import DisabledPair
from .groups import Groups

if TYPE_CHECKING:
    from ...assembly import Assembly

SCALING = 0.1
"""Default velocity and acceleration scaling factors (the Setup Assistant's)."""

ACCELERATION_TIME = 0.5
"""Time a joint's acceleration limit takes to reach its velocity limit from rest [s]."""

KDL = "kdl_kinematics_plugin/KDLKinematicsPlugin"
"""The kinematics solver of each arm."""

FULL_POSE_JOINTS = 6
"""Joints an arm needs for KDL to solve full poses (fewer: position only)."""


def joint_limits_yaml(asm: Assembly) -> str:
    """The text of ``config/joint_limits.yaml``: every moving joint's limits."""
    limits: dict[str, object] = {}
    for joint in asm.joints:
        entry: dict[str, object] = {}
        bounded = joint.type != "continuous" and joint.limits.lower is not None
        entry["has_position_limits"] = bounded
        if bounded:
            entry["min_position"] = float(joint.limits.lower or 0.0)
            entry["max_position"] = float(joint.limits.upper or 0.0)
        entry["has_velocity_limits"] = True
        entry["max_velocity"] = float(joint.limits.velocity)
        entry["has_acceleration_limits"] = True
        entry["max_acceleration"] = float(joint.limits.velocity) / ACCELERATION_TIME
        limits[joint.name] = entry
    doc = {
        "default_velocity_scaling_factor": SCALING,
        "default_acceleration_scaling_factor": SCALING,
        "joint_limits": limits,
    }
    head = (
        "# Joint limits for MoveIt, from the modules (positions [rad or m], velocities\n"
        "# [rad/s or m/s]); the modules give no acceleration limits: each is the one that\n"
        f"# reaches the velocity limit in {ACCELERATION_TIME:g} s [rad/s^2 or m/s^2].\n"
    )
    return head + yaml.safe_dump(doc, sort_keys=False, width=88)


def kinematics_yaml(groups: Groups) -> str:
    """The text of ``config/kinematics.yaml``: the KDL solver for each arm, solving the
    position only for an arm of fewer than :data:`FULL_POSE_JOINTS` joints (it cannot
    reach most orientations: pose goals would fail)."""
    doc: dict[str, dict[str, object]] = {}
    for arm in groups.arms:
        entry: dict[str, object] = {
            "kinematics_solver": KDL,
            "kinematics_solver_search_resolution": 0.005,
            "kinematics_solver_timeout": 0.005,
        }
        if len(arm.joints) < FULL_POSE_JOINTS:
            entry["position_only_ik"] = True
        doc[arm.name] = entry
    return yaml.safe_dump(doc, sort_keys=False, width=88) if doc else "{}\n"


VIRTUAL_JOINT = "virtual_joint"
"""Name of the SRDF's virtual joint (fixed, from ``world`` to the root link)."""


def srdf(asm: Assembly, groups: Groups, root_link: str, disabled: Sequence[DisabledPair]) -> str:
    """The text of ``config/<name>.srdf``.

    Args:
        asm: The robot (its name is the URDF's robot name; its home the ``home`` states).
        groups: Its planning groups.
        root_link: The URDF's root link.
        disabled: The link pairs whose collisions are not checked.
    """
    robot = ET.Element("robot", {"name": asm.name})
    robot.append(
        ET.Comment(
            " Semantic description of the robot for MoveIt (written by modrobot export-ros2,"
            " as the MoveIt Setup Assistant writes it) "
        )
    )
    for arm in groups.arms:
        group = ET.SubElement(robot, "group", {"name": arm.name})
        ET.SubElement(group, "chain", {"base_link": arm.base_link, "tip_link": arm.tip_link})
    for ee in groups.end_effectors:
        group = ET.SubElement(robot, "group", {"name": ee.name})
        for link in ee.links:
            ET.SubElement(group, "link", {"name": link})
        for joint in ee.joints:
            ET.SubElement(group, "joint", {"name": joint})
    home = dict(zip(asm.joint_names, asm.home, strict=True))
    members = [(arm.name, arm.joints) for arm in groups.arms]
    members += [(ee.name, ee.joints) for ee in groups.end_effectors if ee.joints]
    for name, joints in members:
        state = ET.SubElement(robot, "group_state", {"name": "home", "group": name})
        for joint in joints:
            ET.SubElement(state, "joint", {"name": joint, "value": format_float(home[joint])})
    for ee in groups.end_effectors:
        attrs = {"name": ee.name, "parent_link": ee.parent_link, "group": ee.name}
        if ee.parent_group is not None:
            attrs["parent_group"] = ee.parent_group
        ET.SubElement(robot, "end_effector", attrs)
    ET.SubElement(
        robot,
        "virtual_joint",
        {"name": VIRTUAL_JOINT, "type": "fixed", "parent_frame": "world", "child_link": root_link},
    )
    for pair in disabled:
        ET.SubElement(
            robot,
            "disable_collisions",
            {"link1": pair.link1, "link2": pair.link2, "reason": pair.reason},
        )
    ET.indent(robot, "  ")
    return '<?xml version="1.0"?>\n' + str(ET.tostring(robot, encoding="unicode")) + "\n"
