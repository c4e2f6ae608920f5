<?xml version="1.0"?>
<!--
  servicer_7dof: a servicing spacecraft with one 7-DOF arm (3-D capture cases).
  Base: a 500 kg solid box 1.2 x 1.2 x 1.0 m (x, y, z), COM at its frame
  origin: Ixx = Iyy = m (1.2^2 + 1.0^2) / 12 = 101.667, Izz = m (1.2^2 + 1.2^2) / 12
  = 120 kg m^2. The arm's shoulder sits on the top face at (0.4, 0, 0.5) m.
  Arm: 7 revolute joints (shoulder yaw, pitch, roll; elbow pitch; wrist roll,
  pitch, yaw), about 2.9 m from the shoulder to the tool tip, 79 kg plus an
  8 kg gripper: ERA-like proportions scaled down (ERA: 11.3 m, 630 kg, 7 DOF).
  Each link is a solid cylinder along its z axis (radius, length, mass in the
  comment beside it), its inertia the cylinder's formula. Limits: +-270 deg for
  the roll/yaw joints, +-150 deg for the pitch joints, 0.2-0.3 rad/s, 50-200 N m
  (space arms are slow and weak).
-->
<robot name="servicer_7dof">
  <link name="base">
    <inertial>
      <!-- solid box 1.2 x 1.2 x 1.0 m, 500 kg -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="500.0"/>
      <inertia ixx="101.667" ixy="0" ixz="0" iyy="101.667" iyz="0" izz="120"/>
    </inertial>
  </link>
  <joint name="shoulder_yaw" type="revolute">
    <parent link="base"/>
    <child link="shoulder_link"/>
    <origin xyz="0.4 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.2" effort="200"/>
  </joint>
  <link name="shoulder_link">
    <inertial>
      <!-- solid cylinder r 0.08 m, length 0.2 m along z, 12.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.0592" ixy="0" ixz="0" iyy="0.0592" iyz="0" izz="0.0384"/>
    </inertial>
  </link>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_root"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.2" effort="200"/>
  </joint>
  <link name="upper_arm_root">
    <inertial>
      <!-- solid cylinder r 0.08 m, length 0.15 m along z, 10.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.03475" ixy="0" ixz="0" iyy="0.03475" iyz="0" izz="0.032"/>
    </inertial>
  </link>
  <joint name="shoulder_roll" type="revolute">
    <parent link="upper_arm_root"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.2" effort="150"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <!-- solid cylinder r 0.07 m, length 1.0 m along z, 25.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="25.0"/>
      <inertia ixx="2.11396" ixy="0" ixz="0" iyy="2.11396" iyz="0" izz="0.06125"/>
    </inertial>
  </link>
  <joint name="elbow_pitch" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.2" effort="150"/>
  </joint>
  <link name="forearm">
    <inertial>
      <!-- solid cylinder r 0.06 m, length 1.0 m along z, 20.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="20.0"/>
      <inertia ixx="1.68467" ixy="0" ixz="0" iyy="1.68467" iyz="0" izz="0.036"/>
    </inertial>
  </link>
  <joint name="wrist_roll" type="revolute">
    <parent link="forearm"/>
    <child link="wrist_1"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.3" effort="50"/>
  </joint>
  <link name="wrist_1">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.12 m along z, 5.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.009125" ixy="0" ixz="0" iyy="0.009125" iyz="0" izz="0.00625"/>
    </inertial>
  </link>
  <joint name="wrist_pitch" type="revolute">
    <parent link="wrist_1"/>
    <child link="wrist_2"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.3" effort="50"/>
  </joint>
  <link name="wrist_2">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.12 m along z, 4.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0073" ixy="0" ixz="0" iyy="0.0073" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="wrist_yaw" type="revolute">
    <parent link="wrist_2"/>
    <child link="wrist_3"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.3" effort="50"/>
  </joint>
  <link name="wrist_3">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.1 m along z, 3.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.004375" ixy="0" ixz="0" iyy="0.004375" iyz="0" izz="0.00375"/>
    </inertial>
  </link>
  <joint name="gripper_mount" type="fixed">
    <parent link="wrist_3"/>
    <child link="gripper"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="gripper">
    <inertial>
      <!-- gripper: solid box 0.15 x 0.15 x 0.20 m, 8 kg, COM 0.10 m out: I = m (b^2 + c^2) / 12 etc. -->
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.0416667" ixy="0" ixz="0" iyy="0.0416667" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <joint name="tool_tip_mount" type="fixed">
    <parent link="gripper"/>
    <child link="gripper_tip"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
  </joint>
  <link name="gripper_tip">
    <!-- tool centre point: a frame, no mass -->
  </link>
</robot>
