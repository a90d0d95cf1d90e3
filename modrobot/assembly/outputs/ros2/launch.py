"""Launch files of a ROS 2 package, and the RViz configuration they open.

``launch/view.launch.py`` shows the robot in RViz with robot_state_publisher and sliders
for its joints (joint_state_publisher_gui; joint_state_publisher with ``gui:=false``), in
the frame of its root link after the ``prefix`` argument; ``launch/demo.launch.py`` runs
it under ros2_control with mock hardware (``use_mock_hardware:=true``) and starts its
controllers.
Both expand ``urdf/<name>.urdf.xacro`` with xacro at launch time, and name the package's
files with ``PathJoinSubstitution([FindPackageShare(...), "<folder>", "<file>"])``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

RVIZ = "config/view.rviz"
"""The RViz configuration the launch files open."""

EXEC_DEPENDS = (
    "controller_manager",
    "hardware_interface",
    "joint_state_broadcaster",
    "joint_state_publisher",
    "joint_state_publisher_gui",
    "joint_trajectory_controller",
    "launch",
    "launch_ros",
    "robot_state_publisher",
    "ros2launch",
    "rviz2",
    "xacro",
)
"""The packages the launch files run or load (``exec_depend`` of package.xml)."""

_HEAD = '''"""{doc}

    ros2 launch {package} {file}{usage}
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import Command, FindExecutable, LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PACKAGE = {package!r}


def robot_description(*arguments):
    """The URDF: the package's xacro expanded with ``name:=value`` arguments."""
    xacro_file = PathJoinSubstitution([FindPackageShare(PACKAGE), "urdf", {xacro!r}])
    command = [FindExecutable(name="xacro"), " ", xacro_file]
    for name in arguments:
        command += [" ", name, ":=", LaunchConfiguration(name)]
    return {{"robot_description": ParameterValue(Command(command), value_type=str)}}

'''

_VIEW = """
def generate_launch_description():
    rviz_config = PathJoinSubstitution([FindPackageShare(PACKAGE), "config", "view.rviz"])
    description = robot_description("prefix")
    return LaunchDescription(
        [
            DeclareLaunchArgument("prefix", default_value="", description="text before every name"),
            DeclareLaunchArgument("gui", default_value="true", description="joint sliders"),
            Node(
                package="robot_state_publisher",
                executable="robot_state_publisher",
                parameters=[description],
                output="screen",
            ),
            Node(
                package="joint_state_publisher_gui",
                executable="joint_state_publisher_gui",
                condition=IfCondition(LaunchConfiguration("gui")),
            ),
            Node(  # gui:=false: no sliders, and still a frame for every link
                package="joint_state_publisher",
                executable="joint_state_publisher",
                condition=UnlessCondition(LaunchConfiguration("gui")),
            ),
            Node(
                package="rviz2",
                executable="rviz2",
                # the fixed frame: the root link, with the prefix its name was given
                arguments=["-d", rviz_config, "-f", [LaunchConfiguration("prefix"), {root}]],
            ),
        ]
    )
"""

_DEMO = """
CONTROLLERS = {controllers!r}


def generate_launch_description():
    share = FindPackageShare(PACKAGE)
    controllers_file = PathJoinSubstitution([share, "config", "ros2_controllers.yaml"])
    rviz_config = PathJoinSubstitution([share, "config", "view.rviz"])
    description = robot_description("use_mock_hardware", "hardware_plugin")
    spawners = [
        Node(
            package="controller_manager",
            executable="spawner",
            arguments=[name, "--controller-manager", "/controller_manager"],
        )
        for name in ["joint_state_broadcaster", *CONTROLLERS]
    ]
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "use_mock_hardware",
                default_value="true",
                description="drive the joints with mock_components/GenericSystem",
            ),
            DeclareLaunchArgument(
                "hardware_plugin",
                default_value="mock_components/GenericSystem",
                description="the ros2_control hardware plugin when use_mock_hardware is false",
            ),
            DeclareLaunchArgument("rviz", default_value="true", description="open RViz"),
            Node(
                package="robot_state_publisher",
                executable="robot_state_publisher",
                parameters=[description],
                output="screen",
            ),
            Node(
                package="controller_manager",
                executable="ros2_control_node",
                parameters=[description, controllers_file],
                remappings=[("~/robot_description", "/robot_description")],
                output="screen",
            ),
            *spawners,
            Node(
                package="rviz2",
                executable="rviz2",
                arguments=["-d", rviz_config],
                condition=IfCondition(LaunchConfiguration("rviz")),
            ),
        ]
    )
"""


def view_launch(package: str, root_link: str) -> str:
    """The text of ``launch/view.launch.py``, whose RViz shows ``root_link`` (after the
    ``prefix`` argument) as its fixed frame."""
    head = _HEAD.format(
        doc=f"Show {package} in RViz, with a slider for each joint.",
        package=package,
        file="view.launch.py",
        usage=" [prefix:=left_] [gui:=false]",
        xacro=f"{package}.urdf.xacro",
    )
    return head + _VIEW.format(root=json.dumps(root_link))


def demo_launch(package: str, controllers: Sequence[str]) -> str:
    """The text of ``launch/demo.launch.py``, starting ``controllers`` (and the joint state
    broadcaster)."""
    head = _HEAD.format(
        doc=f"Run {package} under ros2_control (mock hardware) with its controllers, in RViz.",
        package=package,
        file="demo.launch.py",
        usage=" [use_mock_hardware:=false hardware_plugin:=PLUGIN] [rviz:=false]",
        xacro=f"{package}.urdf.xacro",
    )
    return head + _DEMO.format(controllers=list(controllers))


def rviz_config(fixed_frame: str) -> str:
    """The text of ``config/view.rviz``: the robot model, its frames and a grid, seen from
    the front, in ``fixed_frame``."""
    return f"""Panels:
  - Class: rviz_common/Displays
    Name: Displays
Visualization Manager:
  Class: ""
  Displays:
    - Class: rviz_default_plugins/Grid
      Name: Grid
      Enabled: true
      Cell Size: 0.1
      Plane Cell Count: 20
      Reference Frame: <Fixed Frame>
    - Class: rviz_default_plugins/RobotModel
      Name: RobotModel
      Enabled: true
      Description Source: Topic
      Description Topic:
        Depth: 5
        Durability Policy: Transient Local
        History Policy: Keep Last
        Reliability Policy: Reliable
        Value: /robot_description
      Visual Enabled: true
      Collision Enabled: false
    - Class: rviz_default_plugins/TF
      Name: TF
      Enabled: false
  Enabled: true
  Global Options:
    Background Color: 48; 48; 48
    Fixed Frame: {fixed_frame}
    Frame Rate: 30
  Name: root
  Tools:
    - Class: rviz_default_plugins/Interact
    - Class: rviz_default_plugins/MoveCamera
    - Class: rviz_default_plugins/Select
  Value: true
  Views:
    Current:
      Class: rviz_default_plugins/Orbit
      Distance: 2.0
      Focal Point:
        X: 0
        Y: 0
        Z: 0.3
      Name: Current View
      Pitch: 0.4
      Yaw: 0.8
      Target Frame: <Fixed Frame>
Window Geometry:
  Height: 800
  Width: 1200
"""
