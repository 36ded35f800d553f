<?xml version="1.0"?>
<!--
  A six-axis arm of the size of a KUKA KR 210 R2700 with its rated 210 kg payload, for
  the test of the controller's discrete-time stability check
  (tests/sim_controller_is_stable_in_discrete_time.rs). It is not KUKA's model.

  Sources of the numbers:
  - Geometry (joint origins and axes): the ROS-Industrial description of the KR 210
    R2700 extra, kuka_experimental/kuka_kr210_support/urdf/kr210r2700extra_macro.xacro,
    which follows KUKA's dimension drawing: axis 2 0.675 m above the base and 0.350 m
    ahead of axis 1, upper arm 1.150 m, axis-4 offset 0.041 m, forearm 1.200 m, flange
    0.215 m beyond axis 5. Zero position: upper arm and forearm horizontal, pointing +x
    (KUKA's home pose is A2 = -90 deg, A3 = +90 deg: upper arm up, forearm forward).
  - Masses: the rated payload of 210 kg (KUKA); the arm's links share about 900 kg of
    the robot's roughly one tonne (an estimate: carousel 400 kg, rocker 220 kg, arm
    housing with the wrist motors 150 kg, forearm 90 kg, wrist 30 kg, flange 5 kg).
  - Inertias: estimates, each link a uniform box a x b x c about its centre of mass,
    I_xx = m (b^2 + c^2) / 12 and so on, with the box sizes in the comments; the
    payload a 0.6 m cube, 0.24 m beyond the flange.
  What the test needs from them is the size of the inertia axis 1 carries at the home
  pose, about 1e3 kg m^2, against the 10 kg m^2 of its motor seen through the gear.
-->
<robot name="kr210_like">
  <link name="base_link"/>

  <joint name="joint_a1" type="revolute">
    <origin xyz="0 0 0.675" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link_1"/>
    <axis xyz="0 0 -1"/>
  </joint>
  <!-- carousel with the axis-2 drive: box 0.9 x 0.8 x 0.6 m -->
  <link name="link_1">
    <inertial>
      <origin xyz="0.10 0 -0.10" rpy="0 0 0"/>
      <mass value="400"/>
      <inertia ixx="33.3" ixy="0" ixz="0" iyy="39.0" iyz="0" izz="48.3"/>
    </inertial>
  </link>

  <joint name="joint_a2" type="revolute">
    <origin xyz="0.350 0 0" rpy="0 0 0"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <axis xyz="0 1 0"/>
  </joint>
  <!-- rocker (upper arm): box 1.3 x 0.35 x 0.4 m -->
  <link name="link_2">
    <inertial>
      <origin xyz="0.575 0 0" rpy="0 0 0"/>
      <mass value="220"/>
      <inertia ixx="5.2" ixy="0" ixz="0" iyy="33.9" iyz="0" izz="33.2"/>
    </inertial>
  </link>

  <joint name="joint_a3" type="revolute">
    <origin xyz="1.150 0 0" rpy="0 0 0"/>
    <parent link="link_2"/>
    <child link="link_3"/>
    <axis xyz="0 1 0"/>
  </joint>
  <!-- arm housing with the wrist motors: box 0.6 x 0.4 x 0.4 m -->
  <link name="link_3">
    <inertial>
      <origin xyz="0.15 0 -0.041" rpy="0 0 0"/>
      <mass value="150"/>
      <inertia ixx="4.0" ixy="0" ixz="0" iyy="6.5" iyz="0" izz="6.5"/>
    </inertial>
  </link>

  <joint name="joint_a4" type="revolute">
    <origin xyz="0 0 -0.041" rpy="0 0 0"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <axis xyz="-1 0 0"/>
  </joint>
  <!-- forearm: box 1.2 x 0.25 x 0.25 m -->
  <link name="link_4">
    <inertial>
      <origin xyz="0.60 0 0" rpy="0 0 0"/>
      <mass value="90"/>
      <inertia ixx="0.94" ixy="0" ixz="0" iyy="11.3" iyz="0" izz="11.3"/>
    </inertial>
  </link>

  <joint name="joint_a5" type="revolute">
    <origin xyz="1.200 0 0" rpy="0 0 0"/>
    <parent link="link_4"/>
    <child link="link_5"/>
    <axis xyz="0 1 0"/>
  </joint>
  <!-- wrist: box 0.3 x 0.25 x 0.25 m -->
  <link name="link_5">
    <inertial>
      <origin xyz="0.10 0 0" rpy="0 0 0"/>
      <mass value="30"/>
      <inertia ixx="0.31" ixy="0" ixz="0" iyy="0.38" iyz="0" izz="0.38"/>
    </inertial>
  </link>

  <joint name="joint_a6" type="revolute">
    <origin xyz="0.215 0 0" rpy="0 0 0"/>
    <parent link="link_5"/>
    <child link="link_6"/>
    <axis xyz="-1 0 0"/>
  </joint>
  <!-- flange: disc of 0.25 m diameter, 0.04 m thick -->
  <link name="link_6">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.04" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
  </link>

  <!-- the rated payload, merged into link_6 by the loader: a 0.6 m cube -->
  <joint name="payload_joint" type="fixed">
    <origin xyz="0.24 0 0" rpy="0 0 0"/>
    <parent link="link_6"/>
    <child link="payload"/>
  </joint>
  <link name="payload">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="210"/>
      <inertia ixx="12.6" ixy="0" ixz="0" iyy="12.6" iyz="0" izz="12.6"/>
    </inertial>
  </link>

  <!-- KUKA's $FLANGE frame: z along the flange axis -->
  <joint name="flange_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
    <parent link="link_6"/>
    <child link="tool0"/>
  </joint>
  <link name="tool0"/>
</robot>
