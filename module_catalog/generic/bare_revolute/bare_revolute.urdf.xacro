<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="bare_revolute" params="axis">
    <link name="in"/>
    <link name="out"/>
    <joint name="joint" type="revolute">
      <parent link="in"/>
      <child link="out"/>
      <axis xyz="${axis}"/>
    </joint>
  </xacro:macro>
</robot>
