<?xml version="1.0"?>
<!--
  four_arm_servicer: a servicing spacecraft with four 7-DOF arms (a tree of
  28 revolute joints: every arm hangs from the base) and two solar arrays fixed
  to the base (merged into it). The speed benchmark's largest robot
  (bench/bench_spatial.cpp); the arm is dual_arm_servicer's, link for link.
  Base: a 1200 kg solid box 2.0 x 1.6 x 1.6 m (x, y, z), COM at its frame
  origin: Ixx = m (1.6^2 + 1.6^2) / 12 = 512, Iyy = Izz = m (2.0^2 + 1.6^2) / 12
  = 656 kg m^2. Solar arrays: two 40 kg plates 2.0 x 1.0 x 0.03 m whose centres
  are 1.8 m out along +y and -y, their frames rotated 90 deg about x (the
  plate's long side along the base's x axis).
  Shoulders: arms a and b on the top face at (0.7, +-0.55, 0.8) m, arms c and
  d on the bottom face at (-0.7, +-0.55, -0.8) m, their shoulder frames turned
  180 deg about x (their z axes point down, away from the face). Document
  order a, b, c, d: arm a's joints are numbered 1..7, b's 8..14, c's 15..21,
  d's 22..28.
  Arm: 7 revolute joints (shoulder yaw, pitch, roll; elbow pitch; wrist roll,
  pitch, yaw), about 2.9 m from the shoulder to the tool tip, 79 kg plus an
  8 kg gripper: ERA-like proportions scaled down (ERA: 11.3 m, 630 kg, 7 DOF).
  Each link is a solid cylinder along its z axis (radius, length, mass in the
  comment beside it), its inertia the cylinder's formula. Limits: +-270 deg for
  the roll/yaw joints, +-150 deg for the pitch joints, 0.2-0.3 rad/s, 50-200 N m
  (space arms are slow and weak). Total mass 1200 + 4 x 87 + 2 x 40 = 1628 kg.
-->
<robot name="four_arm_servicer">
  <link name="base">
    <inertial>
      <!-- solid box 2.0 x 1.6 x 1.6 m, 1200 kg -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1200.0"/>
      <inertia ixx="512" ixy="0" ixz="0" iyy="656" iyz="0" izz="656"/>
    </inertial>
  </link>
  <joint name="arm_a_shoulder_yaw" type="revolute">
    <parent link="base"/>
    <child link="arm_a_shoulder_link"/>
    <origin xyz="0.7 0.55 0.8" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.2" effort="200"/>
  </joint>
  <link name="arm_a_shoulder_link">
    <inertial>
      <!-- solid cylinder r 0.08 m, length 0.2 m along z, 12.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.0592" ixy="0" ixz="0" iyy="0.0592" iyz="0" izz="0.0384"/>
    </inertial>
  </link>
  <joint name="arm_a_shoulder_pitch" type="revolute">
    <parent link="arm_a_shoulder_link"/>
    <child link="arm_a_upper_arm_root"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.2" effort="200"/>
  </joint>
  <link name="arm_a_upper_arm_root">
    <inertial>
      <!-- solid cylinder r 0.08 m, length 0.15 m along z, 10.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.03475" ixy="0" ixz="0" iyy="0.03475" iyz="0" izz="0.032"/>
    </inertial>
  </link>
  <joint name="arm_a_shoulder_roll" type="revolute">
    <parent link="arm_a_upper_arm_root"/>
    <child link="arm_a_upper_arm"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.2" effort="150"/>
  </joint>
  <link name="arm_a_upper_arm">
    <inertial>
      <!-- solid cylinder r 0.07 m, length 1.0 m along z, 25.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="25.0"/>
      <inertia ixx="2.11396" ixy="0" ixz="0" iyy="2.11396" iyz="0" izz="0.06125"/>
    </inertial>
  </link>
  <joint name="arm_a_elbow_pitch" type="revolute">
    <parent link="arm_a_upper_arm"/>
    <child link="arm_a_forearm"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.2" effort="150"/>
  </joint>
  <link name="arm_a_forearm">
    <inertial>
      <!-- solid cylinder r 0.06 m, length 1.0 m along z, 20.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="20.0"/>
      <inertia ixx="1.68467" ixy="0" ixz="0" iyy="1.68467" iyz="0" izz="0.036"/>
    </inertial>
  </link>
  <joint name="arm_a_wrist_roll" type="revolute">
    <parent link="arm_a_forearm"/>
    <child link="arm_a_wrist_1"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.3" effort="50"/>
  </joint>
  <link name="arm_a_wrist_1">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.12 m along z, 5.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.009125" ixy="0" ixz="0" iyy="0.009125" iyz="0" izz="0.00625"/>
    </inertial>
  </link>
  <joint name="arm_a_wrist_pitch" type="revolute">
    <parent link="arm_a_wrist_1"/>
    <child link="arm_a_wrist_2"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.3" effort="50"/>
  </joint>
  <link name="arm_a_wrist_2">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.12 m along z, 4.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0073" ixy="0" ixz="0" iyy="0.0073" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="arm_a_wrist_yaw" type="revolute">
    <parent link="arm_a_wrist_2"/>
    <child link="arm_a_wrist_3"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.3" effort="50"/>
  </joint>
  <link name="arm_a_wrist_3">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.1 m along z, 3.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.004375" ixy="0" ixz="0" iyy="0.004375" iyz="0" izz="0.00375"/>
    </inertial>
  </link>
  <joint name="arm_a_gripper_mount" type="fixed">
    <parent link="arm_a_wrist_3"/>
    <child link="arm_a_tool"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="arm_a_tool">
    <inertial>
      <!-- gripper: solid box 0.15 x 0.15 x 0.20 m, 8 kg, COM 0.10 m out: I = m (b^2 + c^2) / 12 etc. -->
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.0416667" ixy="0" ixz="0" iyy="0.0416667" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <joint name="arm_a_tool_tip_mount" type="fixed">
    <parent link="arm_a_tool"/>
    <child link="arm_a_tool_tip"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
  </joint>
  <link name="arm_a_tool_tip">
    <!-- tool centre point: a frame, no mass -->
  </link>
  <joint name="arm_b_shoulder_yaw" type="revolute">
    <parent link="base"/>
    <child link="arm_b_shoulder_link"/>
    <origin xyz="0.7 -0.55 0.8" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.2" effort="200"/>
  </joint>
  <link name="arm_b_shoulder_link">
    <inertial>
      <!-- solid cylinder r 0.08 m, length 0.2 m along z, 12.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.0592" ixy="0" ixz="0" iyy="0.0592" iyz="0" izz="0.0384"/>
    </inertial>
  </link>
  <joint name="arm_b_shoulder_pitch" type="revolute">
    <parent link="arm_b_shoulder_link"/>
    <child link="arm_b_upper_arm_root"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.2" effort="200"/>
  </joint>
  <link name="arm_b_upper_arm_root">
    <inertial>
      <!-- solid cylinder r 0.08 m, length 0.15 m along z, 10.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.03475" ixy="0" ixz="0" iyy="0.03475" iyz="0" izz="0.032"/>
    </inertial>
  </link>
  <joint name="arm_b_shoulder_roll" type="revolute">
    <parent link="arm_b_upper_arm_root"/>
    <child link="arm_b_upper_arm"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.2" effort="150"/>
  </joint>
  <link name="arm_b_upper_arm">
    <inertial>
      <!-- solid cylinder r 0.07 m, length 1.0 m along z, 25.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="25.0"/>
      <inertia ixx="2.11396" ixy="0" ixz="0" iyy="2.11396" iyz="0" izz="0.06125"/>
    </inertial>
  </link>
  <joint name="arm_b_elbow_pitch" type="revolute">
    <parent link="arm_b_upper_arm"/>
    <child link="arm_b_forearm"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.2" effort="150"/>
  </joint>
  <link name="arm_b_forearm">
    <inertial>
      <!-- solid cylinder r 0.06 m, length 1.0 m along z, 20.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="20.0"/>
      <inertia ixx="1.68467" ixy="0" ixz="0" iyy="1.68467" iyz="0" izz="0.036"/>
    </inertial>
  </link>
  <joint name="arm_b_wrist_roll" type="revolute">
    <parent link="arm_b_forearm"/>
    <child link="arm_b_wrist_1"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.3" effort="50"/>
  </joint>
  <link name="arm_b_wrist_1">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.12 m along z, 5.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.009125" ixy="0" ixz="0" iyy="0.009125" iyz="0" izz="0.00625"/>
    </inertial>
  </link>
  <joint name="arm_b_wrist_pitch" type="revolute">
    <parent link="arm_b_wrist_1"/>
    <child link="arm_b_wrist_2"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.3" effort="50"/>
  </joint>
  <link name="arm_b_wrist_2">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.12 m along z, 4.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0073" ixy="0" ixz="0" iyy="0.0073" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="arm_b_wrist_yaw" type="revolute">
    <parent link="arm_b_wrist_2"/>
    <child link="arm_b_wrist_3"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.3" effort="50"/>
  </joint>
  <link name="arm_b_wrist_3">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.1 m along z, 3.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.004375" ixy="0" ixz="0" iyy="0.004375" iyz="0" izz="0.00375"/>
    </inertial>
  </link>
  <joint name="arm_b_gripper_mount" type="fixed">
    <parent link="arm_b_wrist_3"/>
    <child link="arm_b_tool"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="arm_b_tool">
    <inertial>
      <!-- gripper: solid box 0.15 x 0.15 x 0.20 m, 8 kg, COM 0.10 m out: I = m (b^2 + c^2) / 12 etc. -->
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.0416667" ixy="0" ixz="0" iyy="0.0416667" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <joint name="arm_b_tool_tip_mount" type="fixed">
    <parent link="arm_b_tool"/>
    <child link="arm_b_tool_tip"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
  </joint>
  <link name="arm_b_tool_tip">
    <!-- tool centre point: a frame, no mass -->
  </link>
  <joint name="arm_c_shoulder_yaw" type="revolute">
    <parent link="base"/>
    <child link="arm_c_shoulder_link"/>
    <origin xyz="-0.7 0.55 -0.8" rpy="3.141592653589793 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.2" effort="200"/>
  </joint>
  <link name="arm_c_shoulder_link">
    <inertial>
      <!-- solid cylinder r 0.08 m, length 0.2 m along z, 12.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.0592" ixy="0" ixz="0" iyy="0.0592" iyz="0" izz="0.0384"/>
    </inertial>
  </link>
  <joint name="arm_c_shoulder_pitch" type="revolute">
    <parent link="arm_c_shoulder_link"/>
    <child link="arm_c_upper_arm_root"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.2" effort="200"/>
  </joint>
  <link name="arm_c_upper_arm_root">
    <inertial>
      <!-- solid cylinder r 0.08 m, length 0.15 m along z, 10.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.03475" ixy="0" ixz="0" iyy="0.03475" iyz="0" izz="0.032"/>
    </inertial>
  </link>
  <joint name="arm_c_shoulder_roll" type="revolute">
    <parent link="arm_c_upper_arm_root"/>
    <child link="arm_c_upper_arm"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.2" effort="150"/>
  </joint>
  <link name="arm_c_upper_arm">
    <inertial>
      <!-- solid cylinder r 0.07 m, length 1.0 m along z, 25.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="25.0"/>
      <inertia ixx="2.11396" ixy="0" ixz="0" iyy="2.11396" iyz="0" izz="0.06125"/>
    </inertial>
  </link>
  <joint name="arm_c_elbow_pitch" type="revolute">
    <parent link="arm_c_upper_arm"/>
    <child link="arm_c_forearm"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.2" effort="150"/>
  </joint>
  <link name="arm_c_forearm">
    <inertial>
      <!-- solid cylinder r 0.06 m, length 1.0 m along z, 20.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="20.0"/>
      <inertia ixx="1.68467" ixy="0" ixz="0" iyy="1.68467" iyz="0" izz="0.036"/>
    </inertial>
  </link>
  <joint name="arm_c_wrist_roll" type="revolute">
    <parent link="arm_c_forearm"/>
    <child link="arm_c_wrist_1"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.3" effort="50"/>
  </joint>
  <link name="arm_c_wrist_1">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.12 m along z, 5.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.009125" ixy="0" ixz="0" iyy="0.009125" iyz="0" izz="0.00625"/>
    </inertial>
  </link>
  <joint name="arm_c_wrist_pitch" type="revolute">
    <parent link="arm_c_wrist_1"/>
    <child link="arm_c_wrist_2"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.3" effort="50"/>
  </joint>
  <link name="arm_c_wrist_2">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.12 m along z, 4.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0073" ixy="0" ixz="0" iyy="0.0073" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="arm_c_wrist_yaw" type="revolute">
    <parent link="arm_c_wrist_2"/>
    <child link="arm_c_wrist_3"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.3" effort="50"/>
  </joint>
  <link name="arm_c_wrist_3">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.1 m along z, 3.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.004375" ixy="0" ixz="0" iyy="0.004375" iyz="0" izz="0.00375"/>
    </inertial>
  </link>
  <joint name="arm_c_gripper_mount" type="fixed">
    <parent link="arm_c_wrist_3"/>
    <child link="arm_c_tool"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="arm_c_tool">
    <inertial>
      <!-- gripper: solid box 0.15 x 0.15 x 0.20 m, 8 kg, COM 0.10 m out: I = m (b^2 + c^2) / 12 etc. -->
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.0416667" ixy="0" ixz="0" iyy="0.0416667" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <joint name="arm_c_tool_tip_mount" type="fixed">
    <parent link="arm_c_tool"/>
    <child link="arm_c_tool_tip"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
  </joint>
  <link name="arm_c_tool_tip">
    <!-- tool centre point: a frame, no mass -->
  </link>
  <joint name="arm_d_shoulder_yaw" type="revolute">
    <parent link="base"/>
    <child link="arm_d_shoulder_link"/>
    <origin xyz="-0.7 -0.55 -0.8" rpy="3.141592653589793 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.2" effort="200"/>
  </joint>
  <link name="arm_d_shoulder_link">
    <inertial>
      <!-- solid cylinder r 0.08 m, length 0.2 m along z, 12.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.0592" ixy="0" ixz="0" iyy="0.0592" iyz="0" izz="0.0384"/>
    </inertial>
  </link>
  <joint name="arm_d_shoulder_pitch" type="revolute">
    <parent link="arm_d_shoulder_link"/>
    <child link="arm_d_upper_arm_root"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.2" effort="200"/>
  </joint>
  <link name="arm_d_upper_arm_root">
    <inertial>
      <!-- solid cylinder r 0.08 m, length 0.15 m along z, 10.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.03475" ixy="0" ixz="0" iyy="0.03475" iyz="0" izz="0.032"/>
    </inertial>
  </link>
  <joint name="arm_d_shoulder_roll" type="revolute">
    <parent link="arm_d_upper_arm_root"/>
    <child link="arm_d_upper_arm"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.2" effort="150"/>
  </joint>
  <link name="arm_d_upper_arm">
    <inertial>
      <!-- solid cylinder r 0.07 m, length 1.0 m along z, 25.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="25.0"/>
      <inertia ixx="2.11396" ixy="0" ixz="0" iyy="2.11396" iyz="0" izz="0.06125"/>
    </inertial>
  </link>
  <joint name="arm_d_elbow_pitch" type="revolute">
    <parent link="arm_d_upper_arm"/>
    <child link="arm_d_forearm"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.2" effort="150"/>
  </joint>
  <link name="arm_d_forearm">
    <inertial>
      <!-- solid cylinder r 0.06 m, length 1.0 m along z, 20.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="20.0"/>
      <inertia ixx="1.68467" ixy="0" ixz="0" iyy="1.68467" iyz="0" izz="0.036"/>
    </inertial>
  </link>
  <joint name="arm_d_wrist_roll" type="revolute">
    <parent link="arm_d_forearm"/>
    <child link="arm_d_wrist_1"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.3" effort="50"/>
  </joint>
  <link name="arm_d_wrist_1">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.12 m along z, 5.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.009125" ixy="0" ixz="0" iyy="0.009125" iyz="0" izz="0.00625"/>
    </inertial>
  </link>
  <joint name="arm_d_wrist_pitch" type="revolute">
    <parent link="arm_d_wrist_1"/>
    <child link="arm_d_wrist_2"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.3" effort="50"/>
  </joint>
  <link name="arm_d_wrist_2">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.12 m along z, 4.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0073" ixy="0" ixz="0" iyy="0.0073" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="arm_d_wrist_yaw" type="revolute">
    <parent link="arm_d_wrist_2"/>
    <child link="arm_d_wrist_3"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.3" effort="50"/>
  </joint>
  <link name="arm_d_wrist_3">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.1 m along z, 3.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.004375" ixy="0" ixz="0" iyy="0.004375" iyz="0" izz="0.00375"/>
    </inertial>
  </link>
  <joint name="arm_d_gripper_mount" type="fixed">
    <parent link="arm_d_wrist_3"/>
    <child link="arm_d_tool"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="arm_d_tool">
    <inertial>
      <!-- gripper: solid box 0.15 x 0.15 x 0.20 m, 8 kg, COM 0.10 m out: I = m (b^2 + c^2) / 12 etc. -->
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.0416667" ixy="0" ixz="0" iyy="0.0416667" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <joint name="arm_d_tool_tip_mount" type="fixed">
    <parent link="arm_d_tool"/>
    <child link="arm_d_tool_tip"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
  </joint>
  <link name="arm_d_tool_tip">
    <!-- tool centre point: a frame, no mass -->
  </link>
  <joint name="solar_array_pos_y_mount" type="fixed">
    <parent link="base"/>
    <child link="solar_array_pos_y"/>
    <origin xyz="0 1.8 0" rpy="1.5707963267948966 0 0"/>
  </joint>
  <link name="solar_array_pos_y">
    <inertial>
      <!-- plate 2.0 (x) x 0.03 (y) x 1.0 (z) m in its own frame, 40 kg -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="40.0"/>
      <inertia ixx="3.33633" ixy="0" ixz="0" iyy="16.6667" iyz="0" izz="13.3363"/>
    </inertial>
  </link>
  <joint name="solar_array_neg_y_mount" type="fixed">
    <parent link="base"/>
    <child link="solar_array_neg_y"/>
    <origin xyz="0 -1.8 0" rpy="1.5707963267948966 0 0"/>
  </joint>
  <link name="solar_array_neg_y">
    <inertial>
      <!-- plate 2.0 (x) x 0.03 (y) x 1.0 (z) m in its own frame, 40 kg -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="40.0"/>
      <inertia ixx="3.33633" ixy="0" ixz="0" iyy="16.6667" iyz="0" izz="13.3363"/>
    </inertial>
  </link>
</robot>
