<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(arg modrobot_shared)/primitives.xacro"/>

  <xacro:macro name="tool_flange" params="length radius mass color">
    <link name="flange">
      <xacro:solid_cylinder mass="${mass / 2.0}" radius="${radius}" length="0.01"
                            xyz="0 0 0.005" rgba="0.3 0.3 0.33 1" material="disc"/>
    </link>
    <link name="pointer">
      <xacro:solid_rod mass="${mass / 2.0}" radius="${0.25 * radius}" dx="0" dy="0"
                       dz="${length}" rgba="${color}" material="pointer"/>
    </link>
    <joint name="pointer_mount" type="fixed">
      <parent link="flange"/>
      <child link="pointer"/>
    </joint>
    <link name="tcp"/>
    <joint name="tcp_mount" type="fixed">
      <parent link="pointer"/>
      <child link="tcp"/>
      <origin xyz="0 0 ${length}"/>
    </joint>
  </xacro:macro>
</robot>
