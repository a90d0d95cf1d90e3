<?xml version="1.0"?>
<!--
  Solid primitives shared by the catalog's modules: each macro emits the inertial, visual and
  collision elements of a solid of uniform density, to be placed inside a <link>.
  Any module, built-in or not, includes it with
  <xacro:include filename="$(arg modrobot_shared)/primitives.xacro"/>.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">

  <!-- A box of size sx x sy x sz [m] centred at xyz, mass [kg]. -->
  <xacro:macro name="solid_box"
               params="mass sx sy sz xyz:='0 0 0' rpy:='0 0 0' rgba:='0.75 0.75 0.78 1' material:=light collision:=true">
    <inertial>
      <origin xyz="${xyz}" rpy="${rpy}"/>
      <mass value="${mass}"/>
      <inertia ixx="${mass * (sy * sy + sz * sz) / 12.0}" ixy="0" ixz="0"
               iyy="${mass * (sx * sx + sz * sz) / 12.0}" iyz="0"
               izz="${mass * (sx * sx + sy * sy) / 12.0}"/>
    </inertial>
    <visual>
      <origin xyz="${xyz}" rpy="${rpy}"/>
      <geometry><box size="${sx} ${sy} ${sz}"/></geometry>
      <material name="${material}"><color rgba="${rgba}"/></material>
    </visual>
    <xacro:if value="${collision}">
      <collision>
        <origin xyz="${xyz}" rpy="${rpy}"/>
        <geometry><box size="${sx} ${sy} ${sz}"/></geometry>
      </collision>
    </xacro:if>
  </xacro:macro>

  <!-- A cylinder of radius and length [m] along the z axis of (xyz, rpy), mass [kg]. -->
  <xacro:macro name="solid_cylinder"
               params="mass radius length xyz:='0 0 0' rpy:='0 0 0' rgba:='0.75 0.75 0.78 1' material:=light collision:=true">
    <inertial>
      <origin xyz="${xyz}" rpy="${rpy}"/>
      <mass value="${mass}"/>
      <inertia ixx="${mass * (3 * radius * radius + length * length) / 12.0}" ixy="0" ixz="0"
               iyy="${mass * (3 * radius * radius + length * length) / 12.0}" iyz="0"
               izz="${mass * radius * radius / 2.0}"/>
    </inertial>
    <visual>
      <origin xyz="${xyz}" rpy="${rpy}"/>
      <geometry><cylinder radius="${radius}" length="${length}"/></geometry>
      <material name="${material}"><color rgba="${rgba}"/></material>
    </visual>
    <xacro:if value="${collision}">
      <collision>
        <origin xyz="${xyz}" rpy="${rpy}"/>
        <geometry><cylinder radius="${radius}" length="${length}"/></geometry>
      </collision>
    </xacro:if>
  </xacro:macro>

  <!--
    A cylinder of radius [m] from the link origin to the point (dx, dy, dz) [m], mass [kg].
    A segment shorter than 1 mm becomes a disc 1 mm thick along z.
  -->
  <xacro:macro name="solid_rod"
               params="mass radius dx dy dz rgba:='0.75 0.75 0.78 1' material:=light collision:=true">
    <xacro:property name="rod_len" value="${sqrt(dx * dx + dy * dy + dz * dz)}"/>
    <xacro:if value="${rod_len &gt;= 0.001}">
      <xacro:solid_cylinder mass="${mass}" radius="${radius}" length="${rod_len}"
                            xyz="${dx / 2.0} ${dy / 2.0} ${dz / 2.0}"
                            rpy="0 ${atan2(sqrt(dx * dx + dy * dy), dz)} ${atan2(dy, dx)}"
                            rgba="${rgba}" material="${material}" collision="${collision}"/>
    </xacro:if>
    <xacro:unless value="${rod_len &gt;= 0.001}">
      <xacro:solid_cylinder mass="${mass}" radius="${radius}" length="0.001"
                            rgba="${rgba}" material="${material}" collision="${collision}"/>
    </xacro:unless>
  </xacro:macro>

  <!-- A sphere of radius [m] centred at xyz, mass [kg]. -->
  <xacro:macro name="solid_sphere"
               params="mass radius xyz:='0 0 0' rgba:='0.75 0.75 0.78 1' material:=light collision:=true">
    <inertial>
      <origin xyz="${xyz}"/>
      <mass value="${mass}"/>
      <inertia ixx="${0.4 * mass * radius * radius}" ixy="0" ixz="0"
               iyy="${0.4 * mass * radius * radius}" iyz="0"
               izz="${0.4 * mass * radius * radius}"/>
    </inertial>
    <visual>
      <origin xyz="${xyz}"/>
      <geometry><sphere radius="${radius}"/></geometry>
      <material name="${material}"><color rgba="${rgba}"/></material>
    </visual>
    <xacro:if value="${collision}">
      <collision>
        <origin xyz="${xyz}"/>
        <geometry><sphere radius="${radius}"/></geometry>
      </collision>
    </xacro:if>
  </xacro:macro>

</robot>
