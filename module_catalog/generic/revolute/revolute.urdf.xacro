<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(arg modrobot_shared)/primitives.xacro"/>

  <xacro:macro name="revolute" params="axis offset rpy out_offset radius mass color">
    <xacro:property name="o" value="${[float(v) for v in offset.split()]}"/>
    <xacro:property name="w" value="${[float(v) for v in out_offset.split()]}"/>
    <link name="housing">
      <xacro:solid_rod mass="${0.4 * mass}" radius="${radius}" dx="${o[0]}" dy="${o[1]}"
                       dz="${o[2]}" rgba="${color}" material="housing"/>
    </link>
    <link name="rotor">
      <xacro:solid_sphere mass="${0.2 * mass}" radius="${radius}" rgba="0.85 0.85 0.88 1"
                          material="rotor"/>
    </link>
    <joint name="joint" type="revolute">
      <parent link="housing"/>
      <child link="rotor"/>
      <origin xyz="${offset}" rpy="${rpy}"/>
      <axis xyz="${axis}"/>
    </joint>
    <link name="output">
      <xacro:solid_rod mass="${0.4 * mass}" radius="${0.8 * radius}" dx="${w[0]}" dy="${w[1]}"
                       dz="${w[2]}" rgba="0.85 0.85 0.88 1" material="output"/>
    </link>
    <joint name="output_mount" type="fixed">
      <parent link="rotor"/>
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
