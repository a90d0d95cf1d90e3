<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(arg modrobot_shared)/primitives.xacro"/>

  <xacro:macro name="adapter" params="xyz rpy radius mass color">
    <xacro:property name="p" value="${[float(v) for v in xyz.split()]}"/>
    <link name="in">
      <xacro:if value="${radius &gt; 0}">
        <xacro:solid_rod mass="${mass}" radius="${radius}" dx="${p[0]}" dy="${p[1]}"
                         dz="${p[2]}" rgba="${color}" material="adapter"/>
      </xacro:if>
    </link>
    <link name="out"/>
    <joint name="out_mount" type="fixed">
      <parent link="in"/>
      <child link="out"/>
      <origin xyz="${xyz}" rpy="${rpy}"/>
    </joint>
  </xacro:macro>
</robot>
