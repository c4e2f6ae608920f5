<?xml version="1.0"?>
<!--
  arm6_on_base: a 6-DOF arm (pan, lift, elbow, three wrist joints; UR-like
  layout, 2.0 m from the shoulder to the tool) on a 300 kg spacecraft.
  Base: a solid 1.0 m cube, 300 kg: Ixx = Iyy = Izz = m (1 + 1) / 12 = 50 kg m^2.
  Each link a solid cylinder along z (comment beside it). A camera (2 kg box)
  is fixed to the forearm, off the chain (a fixed side branch, merged into the
  forearm); a flange and a massless tool0 frame end the chain.
-->
<robot name="arm6_on_base">
  <link name="base">
    <inertial>
      <!-- solid cube 1.0 m, 300 kg -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="300.0"/>
      <inertia ixx="50" ixy="0" ixz="0" iyy="50" iyz="0" izz="50"/>
    </inertial>
  </link>
  <joint name="shoulder_pan" type="revolute">
    <parent link="base"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" velocity="0.5" effort="150"/>
  </joint>
  <link name="shoulder_link">
    <inertial>
      <!-- solid cylinder r 0.07 m, length 0.15 m, 8.0 kg -->
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.0248" ixy="0" ixz="0" iyy="0.0248" iyz="0" izz="0.0196"/>
    </inertial>
  </link>
  <joint name="shoulder_lift" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1416" upper="3.1416" velocity="0.5" effort="150"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <!-- solid cylinder r 0.06 m, length 0.8 m, 12.0 kg -->
      <origin xyz="0 0 0.4" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.6508" ixy="0" ixz="0" iyy="0.6508" iyz="0" izz="0.0216"/>
    </inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0 0 0.8" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1416" upper="3.1416" velocity="0.5" effort="100"/>
  </joint>
  <link name="forearm">
    <inertial>
      <!-- solid cylinder r 0.05 m, length 0.7 m, 7.0 kg -->
      <origin xyz="0 0 0.35" rpy="0 0 0"/>
      <mass value="7.0"/>
      <inertia ixx="0.290208" ixy="0" ixz="0" iyy="0.290208" iyz="0" izz="0.00875"/>
    </inertial>
  </link>
  <joint name="camera_mount" type="fixed">
    <parent link="forearm"/>
    <child link="camera"/>
    <origin xyz="0.08 0 0.35" rpy="0 1.5707963267948966 0"/>
  </joint>
  <link name="camera">
    <inertial>
      <!-- camera: 0.1 m cube, 2 kg, COM 5 cm out along its z -->
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.00333333" ixy="0" ixz="0" iyy="0.00333333" iyz="0" izz="0.00333333"/>
    </inertial>
  </link>
  <joint name="wrist_1" type="revolute">
    <parent link="forearm"/>
    <child link="wrist_1_link"/>
    <origin xyz="0 0 0.7" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1416" upper="3.1416" velocity="1.0" effort="30"/>
  </joint>
  <link name="wrist_1_link">
    <inertial>
      <!-- solid cylinder r 0.04 m, length 0.1 m, 2.0 kg -->
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.00246667" ixy="0" ixz="0" iyy="0.00246667" iyz="0" izz="0.0016"/>
    </inertial>
  </link>
  <joint name="wrist_2" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" velocity="1.0" effort="30"/>
  </joint>
  <link name="wrist_2_link">
    <inertial>
      <!-- solid cylinder r 0.04 m, length 0.1 m, 2.0 kg -->
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.00246667" ixy="0" ixz="0" iyy="0.00246667" iyz="0" izz="0.0016"/>
    </inertial>
  </link>
  <joint name="wrist_3" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1416" upper="3.1416" velocity="1.0" effort="30"/>
  </joint>
  <link name="wrist_3_link">
    <inertial>
      <!-- solid cylinder r 0.04 m, length 0.06 m, 1.0 kg -->
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0007" ixy="0" ixz="0" iyy="0.0007" iyz="0" izz="0.0008"/>
    </inertial>
  </link>
  <joint name="flange_mount" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="flange"/>
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
  </joint>
  <link name="flange">
    <inertial>
      <!-- flange disc r 0.04 m, 0.02 m thick, 0.5 kg -->
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000216667" ixy="0" ixz="0" iyy="0.000216667" iyz="0" izz="0.0004"/>
    </inertial>
  </link>
  <joint name="tool0_mount" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.02" rpy="0 0 0"/>
  </joint>
  <link name="tool0">
    <!-- tool frame, no mass -->
  </link>
</robot>
