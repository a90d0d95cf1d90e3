"""ros2_control in a ROS 2 package: the ``ros2_control`` block of the description
(``urdf/<name>.ros2_control.xacro``) and the controllers (``config/ros2_controllers.yaml``,
and ``config/moveit_controllers.yaml`` that tells MoveIt about them).

Every moving joint has a position command interface bounded by its limits (none for a
continuous joint), and position and velocity state interfaces starting at the home
configuration. ``joint_state_broadcaster`` publishes them; one
``joint_trajectory_controller`` drives the arm's joints (every moving joint outside an end
effector), and one more each end effector with joints (a gripper's fingers).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING
from xml.sax.saxutils import quoteattr

import yaml

from ....modules.parameters import format_float
from .groups import Groups

if TYPE_CHECKING:
    from ...assembly import Assembly

UPDATE_RATE = 100
"""Rate of the controller manager's loop [Hz]."""

MOCK = "mock_components/GenericSystem"
"""ros2_control's mock hardware plugin."""

SIMPLE_MANAGER = "moveit_simple_controller_manager/MoveItSimpleControllerManager"
"""MoveIt's controller manager for ros2_control's trajectory controllers."""

TRAJECTORY = "joint_trajectory_controller/JointTrajectoryController"
"""The controller type of the arm and the grippers."""


@dataclass(frozen=True)
class Controller:
    """A joint trajectory controller.

    Attributes:
        name: Controller name (``arm_controller``, ``<end effector>_controller``).
        joints: The joints it drives, in assembly order.
    """

    name: str
    joints: tuple[str, ...]


def controllers(groups: Groups) -> tuple[Controller, ...]:
    """The trajectory controllers: the arm's, then one per end effector with joints."""
    found = [Controller("arm_controller", groups.arm_joints)] if groups.arm_joints else []
    for ee in groups.end_effectors:
        if ee.joints:
            found.append(Controller(f"{ee.name}_controller", ee.joints))
    return tuple(found)


def ros2_control_xacro(asm: Assembly, package: str) -> str:
    """The text of ``urdf/<package>.ros2_control.xacro``: a macro writing the block."""
    lines = [
        '<?xml version="1.0"?>',
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro">',
        f'  <xacro:macro name="{package}_ros2_control"',
        "               params=\"name prefix:='' use_mock_hardware:=true",
        f'                       hardware_plugin:={MOCK}">',
        '    <ros2_control name="${name}" type="system">',
        "      <hardware>",
        '        <xacro:if value="${use_mock_hardware}">',
        f"          <plugin>{MOCK}</plugin>",
        "        </xacro:if>",
        '        <xacro:unless value="${use_mock_hardware}">',
        "          <plugin>${hardware_plugin}</plugin>",
        "        </xacro:unless>",
        "      </hardware>",
    ]
    for joint, home in zip(asm.joints, asm.home, strict=True):
        lines.append(f"      <joint name={quoteattr('${prefix}' + joint.name)}>")
        low, high = joint.limits.lower, joint.limits.upper
        if joint.type != "continuous" and low is not None and high is not None:
            lines.append('        <command_interface name="position">')
            lines.append(f'          <param name="min">{format_float(low)}</param>')
            lines.append(f'          <param name="max">{format_float(high)}</param>')
            lines.append("        </command_interface>")
        else:  # a continuous joint: no bounds
            lines.append('        <command_interface name="position"/>')
        lines.append('        <state_interface name="position">')
        lines.append(f'          <param name="initial_value">{format_float(home)}</param>')
        lines.append("        </state_interface>")
        lines.append('        <state_interface name="velocity"/>')
        lines.append("      </joint>")
    lines += ["    </ros2_control>", "  </xacro:macro>", "</robot>", ""]
    return "\n".join(lines)


def ros2_controllers_yaml(groups: Groups) -> str:
    """The text of ``config/ros2_controllers.yaml``."""
    chosen = controllers(groups)
    manager: dict[str, object] = {"update_rate": UPDATE_RATE}
    manager["joint_state_broadcaster"] = {"type": "joint_state_broadcaster/JointStateBroadcaster"}
    for c in chosen:
        manager[c.name] = {"type": TRAJECTORY}
    doc: dict[str, object] = {"controller_manager": {"ros__parameters": manager}}
    for c in chosen:
        doc[c.name] = {
            "ros__parameters": {
                "joints": list(c.joints),
                "command_interfaces": ["position"],
                "state_interfaces": ["position", "velocity"],
                "allow_partial_joints_goal": True,
            }
        }
    head = "# Controllers of the ros2_control block (launch/demo.launch.py starts them).\n"
    return head + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=88)


def moveit_controllers_yaml(groups: Groups) -> str:
    """The text of ``config/moveit_controllers.yaml``: MoveIt's simple controller manager
    over the trajectory controllers."""
    chosen = controllers(groups)
    manager: dict[str, object] = {"controller_names": [c.name for c in chosen]}
    for c in chosen:
        manager[c.name] = {
            "type": "FollowJointTrajectory",
            "action_ns": "follow_joint_trajectory",
            "default": True,
            "joints": list(c.joints),
        }
    doc = {
        "moveit_controller_manager": SIMPLE_MANAGER,
        "moveit_simple_controller_manager": manager,
    }
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=88)
