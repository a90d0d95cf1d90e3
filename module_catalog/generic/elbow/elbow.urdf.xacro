<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(arg modrobot_shared)/primitives.xacro"/>

  <xacro:macro name="elbow" params="angle length length2 radius mass color">
    <link name="link">
      <xacro:solid_rod mass="${mass / 2.0}" radius="${radius}" dx="0" dy="0" dz="${length}"
                       rgba="${color}" material="bracket"/>
    </link>
    <link name="bend">
      <xacro:solid_rod mass="${mass / 2.0}" radius="${radius}" dx="0" dy="0" dz="${length2}"
                       rgba="${color}" material="bracket"/>
    </link>
    <joint name="bend_mount" type="fixed">
      <parent link="link"/>
      <child link="bend"/>
      <origin xyz="0 0 ${length}" rpy="0 ${angle} 0"/>
    </joint>
    <link name="flange"/>
    <joint name="flange_mount" type="fixed">
      <parent link="bend"/>
      <child link="flange"/>
      <origin xyz="0 0 ${length2}"/>
    </joint>
  </xacro:macro>
</robot>
