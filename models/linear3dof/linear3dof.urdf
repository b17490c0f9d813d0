<?xml version="1.0"?>
<!-- The 3-DOF linear robot of Dietrich et al. (2016), Fig. 3 and Table 1:
     three point masses of 1 kg on one horizontal axis, chained by prismatic joints.
     "r" is the base (driven through the admittance), "q1" and "q2" the upper body.
     The TCP is on the last mass, so x = r + q1 + q2. -->
<robot name="linear3dof">
  <link name="world_anchor"/>
  <link name="platform">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <geometry><box size="0.3 0.3 0.1"/></geometry>
      <material name="platform_grey"><color rgba="0.5 0.5 0.55 1"/></material>
    </visual>
  </link>
  <link name="body1">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.15"/>
      <geometry><sphere radius="0.08"/></geometry>
      <material name="body_blue"><color rgba="0.2 0.4 0.8 1"/></material>
    </visual>
  </link>
  <link name="body2">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.3"/>
      <geometry><sphere radius="0.08"/></geometry>
      <material name="tcp_orange"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
  </link>
  <joint name="world_weld" type="fixed">
    <parent link="world"/>
    <child link="world_anchor"/>
  </joint>
  <joint name="r" type="prismatic">
    <parent link="world_anchor"/>
    <child link="platform"/>
    <axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="1000" velocity="100"/>
  </joint>
  <joint name="q1" type="prismatic">
    <parent link="platform"/>
    <child link="body1"/>
    <axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="1000" velocity="100"/>
  </joint>
  <joint name="q2" type="prismatic">
    <parent link="body1"/>
    <child link="body2"/>
    <axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="1000" velocity="100"/>
  </joint>
  <frame name="tcp" link="body2" xyz="0 0 0" rpy="0 0 0"/>
</robot>
