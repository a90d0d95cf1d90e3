"""MoveIt's configuration files in a ROS 2 package, as the MoveIt Setup Assistant writes
them: ``config/joint_limits.yaml`` (velocity limits from the modules, the scaling factors)
and ``config/kinematics.yaml`` (KDL for each arm).

The modules give no acceleration limits: ``joint_limits.yaml`` says so
(``has_acceleration_limits: false``), as the Setup Assistant writes it from a URDF.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import yaml

from .groups import Groups

if TYPE_CHECKING:
    from ...assembly import Assembly

SCALING = 0.1
"""Default velocity and acceleration scaling factors (the Setup Assistant's)."""

KDL = "kdl_kinematics_plugin/KDLKinematicsPlugin"
"""The kinematics solver of each arm."""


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
        entry["has_acceleration_limits"] = False
        entry["max_acceleration"] = 0.0
        limits[joint.name] = entry
    doc = {
        "default_velocity_scaling_factor": SCALING,
        "default_acceleration_scaling_factor": SCALING,
        "joint_limits": limits,
    }
    head = (
        "# Joint limits for MoveIt, from the modules (positions [rad or m], velocities\n"
        "# [rad/s or m/s]); the modules give no acceleration limits.\n"
    )
    return head + yaml.safe_dump(doc, sort_keys=False, width=88)


def kinematics_yaml(groups: Groups) -> str:
    """The text of ``config/kinematics.yaml``: the KDL solver for each arm."""
    doc = {
        arm.name: {
            "kinematics_solver": KDL,
            "kinematics_solver_search_resolution": 0.005,
            "kinematics_solver_timeout": 0.005,
        }
        for arm in groups.arms
    }
    return yaml.safe_dump(doc, sort_keys=False, width=88) if doc else "{}\n"
