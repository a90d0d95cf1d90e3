<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(arg modrobot_shared)/primitives.xacro"/>

  <xacro:macro name="link" params="length radius density color">
    <link name="tube">
      <xacro:solid_rod mass="${density * length}" radius="${radius}" dx="0" dy="0"
                       dz="${length}" rgba="${color}" material="tube"/>
    </link>
    <link name="flange"/>
    <joint name="flange_mount" type="fixed">
      <parent link="tube"/>
      <child link="flange"/>
      <origin xyz="0 0 ${length}"/>
    </joint>
  </xacro:macro>
</robot>
