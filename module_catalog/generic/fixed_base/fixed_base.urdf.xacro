<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(arg modrobot_shared)/primitives.xacro"/>

  <xacro:macro name="fixed_base" params="height radius color">
    <link name="link">
      <xacro:solid_cylinder mass="5.0" radius="${radius}" length="${height}"
                            xyz="0 0 ${height / 2.0}" rgba="${color}" material="pedestal"/>
    </link>
    <link name="flange"/>
    <joint name="flange_mount" type="fixed">
      <parent link="link"/>
      <child link="flange"/>
      <origin xyz="0 0 ${height}"/>
    </joint>
  </xacro:macro>
</robot>
