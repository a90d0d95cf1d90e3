"""The SRDF of a ROS 2 package (``config/<name>.srdf``), for MoveIt, as the MoveIt Setup
Assistant writes it: a fixed virtual joint to ``world``, the planning groups (an arm chain
per branch, a group per end effector), a ``home`` state of each group with joints, the end
effectors, and the link pairs whose collisions need not be checked.

The SRDF names the links and joints without prefix (``prefix`` empty, as the launch files
expand the description).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from lxml import etree as ET

from ....modules.parameters import format_float
from .collisions import DisabledPair
from .groups import Groups

if TYPE_CHECKING:
    from ...assembly import Assembly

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
