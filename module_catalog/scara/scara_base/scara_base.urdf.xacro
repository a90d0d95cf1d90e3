<?xml version="1.0"?>
<!--
  Base of the modular SCARA "E1": base_link is the table plate, motor the column top where
  the first joint module mounts (the original's base_link -> base_motor -> motor1, whose
  last step is the identity). Masses: the original's placeholder 0.22652 kg per link.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="scara_base" params="">
    <link name="link">
      <inertial>
        <origin xyz="0.1 0 0.002"/>
        <mass value="0.22652"/>
        <inertia ixx="0.0033301" ixy="0" ixz="0" iyy="0.0038228" iyz="0" izz="0.0071524"/>
      </inertial>
      <visual>
        <origin xyz="0.1 0 0.002"/>
        <geometry><box size="0.45 0.42 0.004"/></geometry>
        <material name="plate"><color rgba="0.92 0.92 0.90 1"/></material>
      </visual>
    </link>
    <link name="motor">
      <inertial>
        <origin xyz="-0.0313 0 -0.04"/>
        <mass value="0.22652"/>
        <inertia ixx="0.00023549" ixy="0" ixz="0" iyy="0.00023549" iyz="0" izz="0.00022935"/>
      </inertial>
      <visual>
        <origin xyz="-0.0313 0 -0.04"/>
        <geometry><cylinder radius="0.045" length="0.08"/></geometry>
        <material name="column"><color rgba="0.25 0.25 0.28 1"/></material>
      </visual>
      <collision>
        <origin xyz="-0.0313 0 -0.04"/>
        <geometry><cylinder radius="0.045" length="0.08"/></geometry>
      </collision>
    </link>
    <joint name="motor_mount" type="fixed">
      <parent link="link"/>
      <child link="motor"/>
      <origin xyz="-0.285 0 0.08" rpy="0 0 1.57"/>
    </joint>
  </xacro:macro>
</robot>
