<?xml version="1.0"?>
<!--
  A parallel gripper: palm (root, 0.03 m high along z) -> left / right fingers on prismatic
  joints along +y / -y, 2 mm from the centre when closed. Each finger frame lies at its
  inner face; its tip link at the inner edge of the fingertip; tcp midway between the tips.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(arg modrobot_shared)/primitives.xacro"/>

  <xacro:macro name="gripper" params="finger_length palm_width mass color">
    <link name="palm">
      <xacro:solid_box mass="${0.8 * mass}" sx="0.04" sy="${palm_width}" sz="0.03"
                       xyz="0 0 0.015" rgba="${color}" material="palm"/>
    </link>
    <xacro:macro name="finger" params="side sign">
      <link name="${side}_finger">
        <xacro:solid_box mass="${0.1 * mass}" sx="0.02" sy="0.012" sz="${finger_length}"
                         xyz="0 ${sign * 0.006} ${finger_length / 2.0}"
                         rgba="0.85 0.85 0.88 1" material="finger"/>
      </link>
      <joint name="${side}" type="prismatic">
        <parent link="palm"/>
        <child link="${side}_finger"/>
        <origin xyz="0 ${sign * 0.002} 0.03"/>
        <axis xyz="0 ${sign} 0"/>
      </joint>
      <link name="${side}_tip"/>
      <joint name="${side}_tip_mount" type="fixed">
        <parent link="${side}_finger"/>
        <child link="${side}_tip"/>
        <origin xyz="0 0 ${finger_length}"/>
      </joint>
    </xacro:macro>
    <xacro:finger side="left" sign="1"/>
    <xacro:finger side="right" sign="-1"/>
    <link name="tcp"/>
    <joint name="tcp_mount" type="fixed">
      <parent link="palm"/>
      <child link="tcp"/>
      <origin xyz="0 0 ${0.03 + finger_length}"/>
    </joint>
  </xacro:macro>
</robot>
