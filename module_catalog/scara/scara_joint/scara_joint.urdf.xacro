<?xml version="1.0"?>
<!--
  Joint module of the modular SCARA "E1". Frames and offsets are those of the original
  description: motor -(revolute about +z)-> support -> bar -> out (the next module's motor),
  and support -> tool. The original's motor_inside and fixbar links are merged into motor
  and bar (same frames, masses and geometry). Every original link weighed 0.22652 kg, so
  motor and bar weigh twice that; inertias are those of the solids drawn, combined.
  The yaw 6.2816 of out is the original's two literal yaws 3.14 (bar to fixbar) and 3.1416
  (fixbar to the next motor).
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="scara_joint" params="yaw">
    <link name="motor">
      <inertial>
        <origin xyz="-0.0313 0 0.05005"/>
        <mass value="0.45304"/>
        <inertia ixx="0.00035481" ixy="0" ixz="0" iyy="0.00035481" iyz="0" izz="0.00027001"/>
      </inertial>
      <visual>
        <origin xyz="-0.0313 0 0.0325"/>
        <geometry><cylinder radius="0.04" length="0.065"/></geometry>
        <material name="motor"><color rgba="0.20 0.20 0.22 1"/></material>
      </visual>
      <visual>
        <origin xyz="-0.0313 0 0.0676"/>
        <geometry><cylinder radius="0.028" length="0.0052"/></geometry>
        <material name="rotor"><color rgba="0.60 0.60 0.63 1"/></material>
      </visual>
      <collision>
        <origin xyz="-0.0313 0 0.035"/>
        <geometry><cylinder radius="0.04" length="0.07"/></geometry>
      </collision>
    </link>
    <link name="support">
      <inertial>
        <origin xyz="0 0 0.012"/>
        <mass value="0.22652"/>
        <inertia ixx="6.886208e-05" ixy="0" ixz="0" iyy="6.886208e-05" iyz="0" izz="0.00011597824"/>
      </inertial>
      <visual>
        <origin xyz="0 0 0.012"/>
        <geometry><cylinder radius="0.032" length="0.024"/></geometry>
        <material name="support"><color rgba="0.90 0.45 0.10 1"/></material>
      </visual>
    </link>
    <joint name="joint" type="revolute">
      <parent link="motor"/>
      <child link="support"/>
      <origin xyz="-0.0313 0 0.0702" rpy="0 0 ${yaw}"/>
      <axis xyz="0 0 1"/>
    </joint>
    <link name="bar">
      <inertial>
        <origin xyz="-0.037675 0 0.0145"/>
        <mass value="0.45304"/>
        <inertia ixx="0.00013527" ixy="0" ixz="0.000101226125" iyy="0.00216139" iyz="0"
                 izz="0.00225641"/>
      </inertial>
      <visual>
        <origin xyz="0.00295 0 0.009"/>
        <geometry><box size="0.265 0.05 0.018"/></geometry>
        <material name="bar"><color rgba="0.85 0.85 0.88 1"/></material>
      </visual>
      <visual>
        <origin xyz="-0.0783 0 0.020"/>
        <geometry><box size="0.06 0.06 0.004"/></geometry>
        <material name="fixbar"><color rgba="0.30 0.30 0.33 1"/></material>
      </visual>
      <collision>
        <origin xyz="0.00295 0 0.009"/>
        <geometry><box size="0.265 0.05 0.018"/></geometry>
      </collision>
    </link>
    <joint name="bar_mount" type="fixed">
      <parent link="support"/>
      <child link="bar"/>
      <origin xyz="-0.1155 0 0.0240"/>
    </joint>
    <link name="out"/>
    <joint name="out_mount" type="fixed">
      <parent link="bar"/>
      <child link="out"/>
      <origin xyz="-0.0783 0 0.0180" rpy="0 0 6.2816"/>
    </joint>
    <link name="tool"/>
    <joint name="tool_mount" type="fixed">
      <parent link="support"/>
      <child link="tool"/>
      <origin xyz="-0.245 0 0"/>
    </joint>
  </xacro:macro>
</robot>
