<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(arg modrobot_shared)/primitives.xacro"/>

  <xacro:macro name="prismatic" params="axis offset rpy length out_offset mass color">
    <xacro:property name="a" value="${[float(v) for v in axis.split()]}"/>
    <xacro:property name="n" value="${sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])}"/>
    <xacro:property name="o" value="${[float(v) for v in offset.split()]}"/>
    <xacro:property name="r" value="${[float(v) for v in rpy.split()]}"/>
    <xacro:property name="w" value="${[float(v) for v in out_offset.split()]}"/>
    <!-- the rail, drawn in the input flange's frame: d = R(rpy) axis / |axis| length -->
    <xacro:property name="cr" value="${cos(r[0])}"/>
    <xacro:property name="sr" value="${sin(r[0])}"/>
    <xacro:property name="cp" value="${cos(r[1])}"/>
    <xacro:property name="sp" value="${sin(r[1])}"/>
    <xacro:property name="cy" value="${cos(r[2])}"/>
    <xacro:property name="sy" value="${sin(r[2])}"/>
    <xacro:property name="ux" value="${length * a[0] / n}"/>
    <xacro:property name="uy" value="${length * a[1] / n}"/>
    <xacro:property name="uz" value="${length * a[2] / n}"/>
    <xacro:property name="dx" value="${cy * cp * ux + (cy * sp * sr - sy * cr) * uy + (cy * sp * cr + sy * sr) * uz}"/>
    <xacro:property name="dy" value="${sy * cp * ux + (sy * sp * sr + cy * cr) * uy + (sy * sp * cr - cy * sr) * uz}"/>
    <xacro:property name="dz" value="${-sp * ux + cp * sr * uy + cp * cr * uz}"/>
    <link name="rail">
      <xacro:solid_cylinder mass="${mass}" radius="0.025" length="${length}"
                            xyz="${o[0] + dx / 2.0} ${o[1] + dy / 2.0} ${o[2] + dz / 2.0}"
                            rpy="0 ${atan2(sqrt(dx * dx + dy * dy), dz)} ${atan2(dy, dx)}"
                            rgba="${color}" material="rail"/>
    </link>
    <link name="carriage">
      <xacro:solid_sphere mass="${0.2 * mass}" radius="0.04" rgba="0.90 0.55 0.10 1"
                          material="carriage"/>
    </link>
    <joint name="joint" type="prismatic">
      <parent link="rail"/>
      <child link="carriage"/>
      <origin xyz="${offset}" rpy="${rpy}"/>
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
