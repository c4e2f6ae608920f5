<?xml version="1.0"?>
<!--
  dual_arm_servicer: a servicing spacecraft with two 7-DOF arms (a tree: both
  arms hang from the base) and a solar array fixed to the base (merged into it).
  Base: an 800 kg solid box 1.6 x 1.2 x 1.2 m: Ixx = m (1.2^2 + 1.2^2) / 12 = 192,
  Iyy = Izz = m (1.6^2 + 1.2^2) / 12 = 266.667 kg m^2. Solar array: a 40 kg plate
  2.0 x 1.0 x 0.03 m whose centre is 1.6 m out along -y, its frame rotated 90 deg
  about x (the plate's long side along the base's x axis).
  Shoulders on the top face at (0.6, +-0.45, 0.6) m; left arm first in the
  document, so its joints are numbered 1..7, the right arm's 8..14.
  Arm: 7 revolute joints (shoulder yaw, pitch, roll; elbow pitch; wrist roll,
  pitch, yaw), about 2.9 m from the shoulder to the tool tip, 79 kg plus an
  8 kg gripper: ERA-like proportions scaled down (ERA: 11.3 m, 630 kg, 7 DOF).
  Each link is a solid cylinder along its z axis (radius, length, mass in the
  comment beside it), its inertia the cylinder's formula. Limits: +-270 deg for
  the roll/yaw joints, +-150 deg for the pitch joints, 0.2-0.3 rad/s, 50-200 N m
  (space arms are slow and weak).
-->
<robot name="dual_arm_servicer">
  <link name="base">
    <inertial>
      <!-- solid box 1.6 x 1.2 x 1.2 m, 800 kg -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="800.0"/>
      <inertia ixx="192" ixy="0" ixz="0" iyy="266.667" iyz="0" izz="266.667"/>
    </inertial>
  </link>
  <joint name="left_shoulder_yaw" type="revolute">
    <parent link="base"/>
    <child link="left_shoulder_link"/>
    <origin xyz="0.6 0.45 0.6" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.2" effort="200"/>
  </joint>
  <link name="left_shoulder_link">
    <inertial>
      <!-- solid cylinder r 0.08 m, length 0.2 m along z, 12.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.0592" ixy="0" ixz="0" iyy="0.0592" iyz="0" izz="0.0384"/>
    </inertial>
  </link>
  <joint name="left_shoulder_pitch" type="revolute">
    <parent link="left_shoulder_link"/>
    <child link="left_upper_arm_root"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.2" effort="200"/>
  </joint>
  <link name="left_upper_arm_root">
    <inertial>
      <!-- solid cylinder r 0.08 m, length 0.15 m along z, 10.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.03475" ixy="0" ixz="0" iyy="0.03475" iyz="0" izz="0.032"/>
    </inertial>
  </link>
  <joint name="left_shoulder_roll" type="revolute">
    <parent link="left_upper_arm_root"/>
    <child link="left_upper_arm"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.2" effort="150"/>
  </joint>
  <link name="left_upper_arm">
    <inertial>
      <!-- solid cylinder r 0.07 m, length 1.0 m along z, 25.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="25.0"/>
      <inertia ixx="2.11396" ixy="0" ixz="0" iyy="2.11396" iyz="0" izz="0.06125"/>
    </inertial>
  </link>
  <joint name="left_elbow_pitch" type="revolute">
    <parent link="left_upper_arm"/>
    <child link="left_forearm"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.2" effort="150"/>
  </joint>
  <link name="left_forearm">
    <inertial>
      <!-- solid cylinder r 0.06 m, length 1.0 m along z, 20.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="20.0"/>
      <inertia ixx="1.68467" ixy="0" ixz="0" iyy="1.68467" iyz="0" izz="0.036"/>
    </inertial>
  </link>
  <joint name="left_wrist_roll" type="revolute">
    <parent link="left_forearm"/>
    <child link="left_wrist_1"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.3" effort="50"/>
  </joint>
  <link name="left_wrist_1">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.12 m along z, 5.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.009125" ixy="0" ixz="0" iyy="0.009125" iyz="0" izz="0.00625"/>
    </inertial>
  </link>
  <joint name="left_wrist_pitch" type="revolute">
    <parent link="left_wrist_1"/>
    <child link="left_wrist_2"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.3" effort="50"/>
  </joint>
  <link name="left_wrist_2">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.12 m along z, 4.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0073" ixy="0" ixz="0" iyy="0.0073" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="left_wrist_yaw" type="revolute">
    <parent link="left_wrist_2"/>
    <child link="left_wrist_3"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.3" effort="50"/>
  </joint>
  <link name="left_wrist_3">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.1 m along z, 3.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.004375" ixy="0" ixz="0" iyy="0.004375" iyz="0" izz="0.00375"/>
    </inertial>
  </link>
  <joint name="left_gripper_mount" type="fixed">
    <parent link="left_wrist_3"/>
    <child link="left_tool"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="left_tool">
    <inertial>
      <!-- gripper: solid box 0.15 x 0.15 x 0.20 m, 8 kg, COM 0.10 m out: I = m (b^2 + c^2) / 12 etc. -->
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.0416667" ixy="0" ixz="0" iyy="0.0416667" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <joint name="left_tool_tip_mount" type="fixed">
    <parent link="left_tool"/>
    <child link="left_tool_tip"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
  </joint>
  <link name="left_tool_tip">
    <!-- tool centre point: a frame, no mass -->
  </link>
  <joint name="right_shoulder_yaw" type="revolute">
    <parent link="base"/>
    <child link="right_shoulder_link"/>
    <origin xyz="0.6 -0.45 0.6" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.2" effort="200"/>
  </joint>
  <link name="right_shoulder_link">
    <inertial>
      <!-- solid cylinder r 0.08 m, length 0.2 m along z, 12.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.0592" ixy="0" ixz="0" iyy="0.0592" iyz="0" izz="0.0384"/>
    </inertial>
  </link>
  <joint name="right_shoulder_pitch" type="revolute">
    <parent link="right_shoulder_link"/>
    <child link="right_upper_arm_root"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.2" effort="200"/>
  </joint>
  <link name="right_upper_arm_root">
    <inertial>
      <!-- solid cylinder r 0.08 m, length 0.15 m along z, 10.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.03475" ixy="0" ixz="0" iyy="0.03475" iyz="0" izz="0.032"/>
    </inertial>
  </link>
  <joint name="right_shoulder_roll" type="revolute">
    <parent link="right_upper_arm_root"/>
    <child link="right_upper_arm"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.2" effort="150"/>
  </joint>
  <link name="right_upper_arm">
    <inertial>
      <!-- solid cylinder r 0.07 m, length 1.0 m along z, 25.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="25.0"/>
      <inertia ixx="2.11396" ixy="0" ixz="0" iyy="2.11396" iyz="0" izz="0.06125"/>
    </inertial>
  </link>
  <joint name="right_elbow_pitch" type="revolute">
    <parent link="right_upper_arm"/>
    <child link="right_forearm"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.2" effort="150"/>
  </joint>
  <link name="right_forearm">
    <inertial>
      <!-- solid cylinder r 0.06 m, length 1.0 m along z, 20.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="20.0"/>
      <inertia ixx="1.68467" ixy="0" ixz="0" iyy="1.68467" iyz="0" izz="0.036"/>
    </inertial>
  </link>
  <joint name="right_wrist_roll" type="revolute">
    <parent link="right_forearm"/>
    <child link="right_wrist_1"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.3" effort="50"/>
  </joint>
  <link name="right_wrist_1">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.12 m along z, 5.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.009125" ixy="0" ixz="0" iyy="0.009125" iyz="0" izz="0.00625"/>
    </inertial>
  </link>
  <joint name="right_wrist_pitch" type="revolute">
    <parent link="right_wrist_1"/>
    <child link="right_wrist_2"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="0.3" effort="50"/>
  </joint>
  <link name="right_wrist_2">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.12 m along z, 4.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0073" ixy="0" ixz="0" iyy="0.0073" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="right_wrist_yaw" type="revolute">
    <parent link="right_wrist_2"/>
    <child link="right_wrist_3"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="0.3" effort="50"/>
  </joint>
  <link name="right_wrist_3">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.1 m along z, 3.0 kg, COM at mid-length: Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2 -->
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.004375" ixy="0" ixz="0" iyy="0.004375" iyz="0" izz="0.00375"/>
    </inertial>
  </link>
  <joint name="right_gripper_mount" type="fixed">
    <parent link="right_wrist_3"/>
    <child link="right_tool"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="right_tool">
    <inertial>
      <!-- gripper: solid box 0.15 x 0.15 x 0.20 m, 8 kg, COM 0.10 m out: I = m (b^2 + c^2) / 12 etc. -->
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.0416667" ixy="0" ixz="0" iyy="0.0416667" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <joint name="right_tool_tip_mount" type="fixed">
    <parent link="right_tool"/>
    <child link="right_tool_tip"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
  </joint>
  <link name="right_tool_tip">
    <!-- tool centre point: a frame, no mass -->
  </link>
  <joint name="solar_array_mount" type="fixed">
    <parent link="base"/>
    <child link="solar_array"/>
    <origin xyz="0 -1.6 0" rpy="1.5707963267948966 0 0"/>
  </joint>
  <link name="solar_array">
    <inertial>
      <!-- plate 2.0 (x) x 0.03 (y) x 1.0 (z) m in its own frame, 40 kg -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="40.0"/>
      <inertia ixx="3.33633" ixy="0" ixz="0" iyy="16.6667" iyz="0" izz="13.3363"/>
    </inertial>
  </link>
</robot>
