"""Assemblies: module instances, xacro expansion, URDF, MJCF, Pinocchio and build outputs."""
