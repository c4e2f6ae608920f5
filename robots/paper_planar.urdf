<?xml version="1.0"?>
<!--
  paper_planar: the paper's planar robot (core/planar/model.h reference_robot(), the
  SPART toolkit's planar example) as a spatial URDF. Motion stays in the x-y
  plane: z-axis revolute joints, all centres of mass on the x axis.
  Base: 100 kg, Izz = 4.1667 kg m^2 (the paper's figure). The out-of-plane
  moments are not in the paper: a solid cube of side 0.5 m has
  Ixx = Iyy = Izz = m s^2 / 6 = 4.1667 kg m^2, so the base is that cube.
  Links: 1 m, 10 kg, COM at 0.5 m, Izz = 0.8354 kg m^2 (the paper's figure).
  Out of plane: a solid bar 1 m x w x w has Izz = Iyy = m (1 + w^2) / 12 and
  Ixx = m w^2 / 6; Izz = 0.8354 gives w^2 = 0.0024800 m^2 (w = 5 cm), so
  Iyy = 0.8354 and Ixx = 10 * 0.00248 / 6 = 0.0041333 kg m^2.
  Joint 1 at (0.25, 0, 0) m in the base frame; joints 2 and 3 and the
  end-effector frame 1 m along each link's x axis. Continuous joints: the
  planar model has no joint limits.
-->
<robot name="paper_planar">
  <link name="base">
    <inertial>
      <!-- cube 0.5 m, 100 kg; Izz from the paper -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="100.0"/>
      <inertia ixx="4.1667" ixy="0" ixz="0" iyy="4.1667" iyz="0" izz="4.1667"/>
    </inertial>
  </link>
  <joint name="joint_1" type="continuous">
    <parent link="base"/>
    <child link="link_1"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link_1">
    <inertial>
      <!-- bar 1 m x 5 cm x 5 cm, 10 kg, COM at 0.5 m; Izz from the paper -->
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.0041333" ixy="0" ixz="0" iyy="0.8354" iyz="0" izz="0.8354"/>
    </inertial>
  </link>
  <joint name="joint_2" type="continuous">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link_2">
    <inertial>
      <!-- bar 1 m x 5 cm x 5 cm, 10 kg, COM at 0.5 m; Izz from the paper -->
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.0041333" ixy="0" ixz="0" iyy="0.8354" iyz="0" izz="0.8354"/>
    </inertial>
  </link>
  <joint name="joint_3" type="continuous">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link_3">
    <inertial>
      <!-- bar 1 m x 5 cm x 5 cm, 10 kg, COM at 0.5 m; Izz from the paper -->
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.0041333" ixy="0" ixz="0" iyy="0.8354" iyz="0" izz="0.8354"/>
    </inertial>
  </link>
  <joint name="end_effector_mount" type="fixed">
    <parent link="link_3"/>
    <child link="end_effector"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="end_effector">
    <!-- the end-effector point: a frame, no mass -->
  </link>
</robot>
