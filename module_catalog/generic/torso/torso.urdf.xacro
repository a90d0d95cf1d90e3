<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(arg modrobot_shared)/primitives.xacro"/>

  <xacro:macro name="torso" params="height width shoulder_angle mass color">
    <link name="body">
      <xacro:solid_box mass="${mass}" sx="0.15" sy="${width - 0.04}" sz="${height}"
                       xyz="0 0 ${height / 2.0}" rgba="${color}" material="torso"/>
    </link>
    <link name="left"/>
    <joint name="left_mount" type="fixed">
      <parent link="body"/>
      <child link="left"/>
      <origin xyz="0 ${width / 2.0} ${height - 0.05}" rpy="${-shoulder_angle} 0 0"/>
    </joint>
    <link name="right"/>
    <joint name="right_mount" type="fixed">
      <parent link="body"/>
      <child link="right"/>
      <origin xyz="0 ${-width / 2.0} ${height - 0.05}" rpy="${shoulder_angle} 0 0"/>
    </joint>
    <link name="top"/>
    <joint name="top_mount" type="fixed">
      <parent link="body"/>
      <child link="top"/>
      <origin xyz="0 0 ${height}"/>
    </joint>
  </xacro:macro>
</robot>
