"""Kinematics of an assembly: the Pinocchio model (FK, Jacobians), inverse kinematics,
the workspace, and pictures of the robot."""
