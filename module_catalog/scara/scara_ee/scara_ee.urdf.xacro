<?xml version="1.0"?>
<!-- End effector of the modular SCARA "E1": a pointer whose frame (ee_link) reaches targets. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="scara_ee" params="">
    <link name="link">
      <inertial>
        <origin xyz="0 0 0.03"/>
        <mass value="0.22652"/>
        <inertia ixx="7.158e-05" ixy="0" ixz="0" iyy="7.158e-05" iyz="0" izz="7.2486e-06"/>
      </inertial>
      <visual>
        <origin xyz="0 0 0.03"/>
        <geometry><cylinder radius="0.008" length="0.06"/></geometry>
        <material name="pointer"><color rgba="0.80 0.10 0.10 1"/></material>
      </visual>
      <visual>
        <geometry><sphere radius="0.009"/></geometry>
        <material name="tip"><color rgba="1.0 0.85 0.0 1"/></material>
      </visual>
    </link>
  </xacro:macro>
</robot>
