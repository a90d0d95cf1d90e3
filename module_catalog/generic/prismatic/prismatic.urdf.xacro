<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(arg modrobot_shared)/primitives.xacro"/>

  <xacro:macro name="prismatic" params="axis length out_offset mass color">
    <xacro:property name="a" value="${[float(v) for v in axis.split()]}"/>
    <xacro:property name="n" value="${sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])}"/>
    <xacro:property name="w" value="${[float(v) for v in out_offset.split()]}"/>
    <link name="rail">
      <xacro:solid_rod mass="${mass}" radius="0.025" dx="${length * a[0] / n}"
                       dy="${length * a[1] / n}" dz="${length * a[2] / n}" rgba="${color}"
                       material="rail"/>
    </link>
    <link name="carriage">
      <xacro:solid_sphere mass="${0.2 * mass}" radius="0.04" rgba="0.90 0.55 0.10 1"
                          material="carriage"/>
    </link>
    <joint name="joint" type="prismatic">
      <parent link="rail"/>
      <child link="carriage"/>
      <axis xyz="${axis}"/>
    </joint>
    <link name="output">
      <xacro:solid_rod mass="${0.05 * mass}" radius="0.02" dx="${w[0]}" dy="${w[1]}"
                       dz="${w[2]}" rgba="0.85 0.85 0.88 1" material="output"/>
    </link>
    <joint name="output_mount" type="fixed">
      <parent link="carriage"/>
      <child link="output"/>
    </joint>
    <link name="flange"/>
    <joint name="flange_mount" type="fixed">
      <parent link="output"/>
      <child link="flange"/>
      <origin xyz="${out_offset}"/>
    </joint>
  </xacro:macro>
</robot>
