<?xml version="1.0"?>
<!--
  The two-axis flexible-joint robot of MODEL.md: axes 2 and 3 of a large industrial
  robot, moving in the vertical x-z plane. Both joints rotate about +y (a positive
  rotation turns +z towards +x). At q = 0 link 1 points up (+z) and link 2 forward (+x).

    l1 = 1.10 m, l2 = 1.40 m, m1 = 90 kg, m2 = 80 kg, c1 = c2 = 0.5,
    I1 = 12 kg m^2, I2 = 15 kg m^2 (about y through the centre of mass).

  Only iyy enters the planar dynamics; ixx and izz are plausible values for a long
  link (small about its own axis) that satisfy the triangle inequality.
  The joint flexibility (gears, motors, friction) and the sensors are in
  two_axis.flex.toml.
-->
<robot name="two_axis">
  <link name="base_link"/>

  <joint name="joint1" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link1"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="9000" velocity="2.0"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.55" rpy="0 0 0"/>
      <mass value="90"/>
      <inertia ixx="12.0" ixy="0" ixz="0" iyy="12.0" iyz="0" izz="1.5"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">
    <origin xyz="0 0 1.10" rpy="0 0 0"/>
    <parent link="link1"/>
    <child link="link2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="5000" velocity="2.5"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.70 0 0" rpy="0 0 0"/>
      <mass value="80"/>
      <inertia ixx="1.2" ixy="0" ixz="0" iyy="15.0" iyz="0" izz="15.0"/>
    </inertial>
  </link>

  <!-- The tool centre point at l2 along link 2; its axes are those of link 2. -->
  <joint name="tool_joint" type="fixed">
    <origin xyz="1.40 0 0" rpy="0 0 0"/>
    <parent link="link2"/>
    <child link="tool"/>
  </joint>

  <link name="tool"/>
</robot>
