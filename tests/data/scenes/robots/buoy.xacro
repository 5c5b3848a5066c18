<?xml version="1.0"?>
<!-- uwscene test robot in xacro: the scene names buoy_uwsim.urdf, which sync writes -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="buoy">
  <xacro:property name="r" value="0.25"/>
  <link name="base_link">
    <inertial><mass value="${4/3*pi*r**3*1000}"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    <visual><geometry><sphere radius="${r}"/></geometry></visual>
    <collision><geometry><sphere radius="${r}"/></geometry></collision>
  </link>
</robot>
