"""A ROS 2 description package of an assembly, with its MoveIt configuration: package
files, the xacro description with ros2_control, controllers, SRDF (planning groups and
disabled collision pairs), launch files and meshes (see ``docs/ros2.md``)."""

from .collisions import DisabledPair, disabled_pairs
from .export import PACKAGE, Ros2Package, export_ros2
from .groups import Arm, EndEffector, Groups, planning_groups
from .package import Maintainer, check_package_name

__all__ = [
    "PACKAGE",
    "Arm",
    "DisabledPair",
    "EndEffector",
    "Groups",
    "Maintainer",
    "Ros2Package",
    "check_package_name",
    "disabled_pairs",
    "export_ros2",
    "planning_groups",
]
