<?xml version="1.0"?>
<!--
  Agilebot GBT-C5A with a two-finger parallel gripper, for arm_planner.

  Written for this project from the kinematic facts in DESIGN.md section 4 (joint origins,
  axes and limits of the official description); geometry is primitive shapes sized like the
  real links, and masses are small plausible values, because the arm runs gravity
  compensated (as the real controller does).

  Frames at q = 0 (base frame): the upper arm and forearm lie along +x, the flange
  (link6 origin) is at (0.810, 0.1946, 0.0547) m with its z axis along +y.

  Gripper: finger joints are 0 when closed and 0.04 m when fully open (0.08 m between the
  pads); the right finger mimics the left. The tcp link is the grasp point, 0.125 m beyond
  the flange along the flange z axis, 10 mm inside the fingertips.
-->
<robot name="gbt_c5a">

  <material name="grey"><color rgba="0.75 0.75 0.78 1.0"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.22 1.0"/></material>

  <!-- Pedestal up to the joint1 bearing (z = 0.094). -->
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.047" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="8.57e-3" ixy="0" ixz="0" iyy="8.57e-3" iyz="0" izz="1.125e-2"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.047" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.094"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.047" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.094"/></geometry>
    </collision>
  </link>

  <!-- Shoulder column: from the joint1 bearing up past the joint2 axis (z 0.094 .. 0.204). -->
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.055" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="6.19e-3" ixy="0" ixz="0" iyy="6.19e-3" iyz="0" izz="6.34e-3"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.055" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.11"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.055" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.11"/></geometry>
    </collision>
  </link>

  <!-- Upper arm: 0.425 m along the link2 x axis (joint2 to joint3). -->
  <link name="link2">
    <inertial>
      <origin xyz="0.2125 0 0" rpy="0 1.5708 0"/>
      <mass value="4.0"/>
      <inertia ixx="6.38e-2" ixy="0" ixz="0" iyy="6.38e-2" iyz="0" izz="7.2e-3"/>
    </inertial>
    <visual>
      <origin xyz="0.2125 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.06" length="0.425"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.2125 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.06" length="0.425"/></geometry>
    </collision>
  </link>

  <!-- Forearm: 0.385 m along the link3 -x axis (joint3 to joint4). -->
  <link name="link3">
    <inertial>
      <origin xyz="-0.1925 0 -0.0042" rpy="0 1.5708 0"/>
      <mass value="2.5"/>
      <inertia ixx="3.24e-2" ixy="0" ixz="0" iyy="3.24e-2" iyz="0" izz="3.13e-3"/>
    </inertial>
    <visual>
      <origin xyz="-0.1925 0 -0.0042" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.05" length="0.385"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="-0.1925 0 -0.0042" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.05" length="0.385"/></geometry>
    </collision>
  </link>

  <!-- Wrist 1: the housing of joint5, a cylinder around the joint5 axis (link4 y). -->
  <link name="link4">
    <inertial>
      <origin xyz="0 0.016 0.052" rpy="1.5708 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="1.82e-3" ixy="0" ixz="0" iyy="1.82e-3" iyz="0" izz="1.22e-3"/>
    </inertial>
    <visual>
      <origin xyz="0 0.016 0.052" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.045" length="0.11"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0.016 0.052" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.045" length="0.11"/></geometry>
    </collision>
  </link>

  <!-- Wrist 2: the housing of joint6, a cylinder around the joint6 axis (link5 y). -->
  <link name="link5">
    <inertial>
      <origin xyz="0 0.03 -0.052" rpy="1.5708 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="9.7e-4" ixy="0" ixz="0" iyy="9.7e-4" iyz="0" izz="1.22e-3"/>
    </inertial>
    <visual>
      <origin xyz="0 0.03 -0.052" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.045" length="0.06"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0.03 -0.052" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.045" length="0.06"/></geometry>
    </collision>
  </link>

  <!-- Wrist 3 and tool flange; the link6 origin is the flange face. -->
  <link name="link6">
    <inertial>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="1.3e-4" ixy="0" ixz="0" iyy="1.3e-4" iyz="0" izz="2.4e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.02"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.02"/></geometry>
    </collision>
  </link>

  <joint name="joint1" type="revolute">
    <origin xyz="0 0 0.094" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="1"/>
  </joint>

  <joint name="joint2" type="revolute">
    <origin xyz="0 0.063 0.084" rpy="-1.5708 0 0"/>
    <parent link="link1"/>
    <child link="link2"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.4835" upper="4.6251" effort="100" velocity="1"/>
  </joint>

  <joint name="joint3" type="revolute">
    <origin xyz="0.425 0 0" rpy="-3.1416 0 3.1416"/>
    <parent link="link2"/>
    <child link="link3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.81" upper="2.81" effort="100" velocity="1"/>
  </joint>

  <joint name="joint4" type="revolute">
    <origin xyz="-0.385 0 -0.0083" rpy="-3.1416 0 3.1416"/>
    <parent link="link3"/>
    <child link="link4"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.4835" upper="4.6251" effort="100" velocity="1"/>
  </joint>

  <joint name="joint5" type="revolute">
    <origin xyz="0 0.0713 0.052" rpy="1.5708 0 0"/>
    <parent link="link4"/>
    <child link="link5"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="1"/>
  </joint>

  <joint name="joint6" type="revolute">
    <origin xyz="0 0.0713 -0.052" rpy="-1.5708 0 0"/>
    <parent link="link5"/>
    <child link="link6"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="1"/>
  </joint>

  <!-- Gripper body: 0.06 m deep from the flange; fingers slide along its y axis. -->
  <link name="gripper_base">
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="6.54e-4" ixy="0" ixz="0" iyy="2.54e-4" iyz="0" izz="6.08e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><box size="0.05 0.11 0.06"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><box size="0.05 0.11 0.06"/></geometry>
    </collision>
  </link>

  <joint name="gripper_mount_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link6"/>
    <child link="gripper_base"/>
  </joint>

  <!-- Fingers: 0.075 m long pads whose inner faces sit 1 mm off the centre plane when
       closed, so the closed fingers do not start in contact with each other. -->
  <link name="gripper_finger_left">
    <inertial>
      <origin xyz="0 0.0085 0.0375" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2.44e-5" ixy="0" ixz="0" iyy="2.51e-5" iyz="0" izz="2.6e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0.0085 0.0375" rpy="0 0 0"/>
      <geometry><box size="0.02 0.015 0.075"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0.0085 0.0375" rpy="0 0 0"/>
      <geometry><box size="0.02 0.015 0.075"/></geometry>
    </collision>
  </link>

  <link name="gripper_finger_right">
    <inertial>
      <origin xyz="0 -0.0085 0.0375" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2.44e-5" ixy="0" ixz="0" iyy="2.51e-5" iyz="0" izz="2.6e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0085 0.0375" rpy="0 0 0"/>
      <geometry><box size="0.02 0.015 0.075"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0085 0.0375" rpy="0 0 0"/>
      <geometry><box size="0.02 0.015 0.075"/></geometry>
    </collision>
  </link>

  <joint name="gripper_finger_left_joint" type="prismatic">
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
    <parent link="gripper_base"/>
    <child link="gripper_finger_left"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/>
  </joint>

  <joint name="gripper_finger_right_joint" type="prismatic">
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
    <parent link="gripper_base"/>
    <child link="gripper_finger_right"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/>
    <mimic joint="gripper_finger_left_joint" multiplier="1" offset="0"/>
  </joint>

  <!-- Tool centre point: between the finger pads, 10 mm inside the tips (tips at 0.135 m). -->
  <!-- A token mass so physics loaders keep a tcp body whose pose can be read directly
       (rapier3d-urdf drops empty links on fixed joints). -->
  <link name="tcp">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-8" ixy="0" ixz="0" iyy="1e-8" iyz="0" izz="1e-8"/>
    </inertial>
  </link>

  <joint name="tcp_joint" type="fixed">
    <origin xyz="0 0 0.125" rpy="0 0 0"/>
    <parent link="gripper_base"/>
    <child link="tcp"/>
  </joint>

</robot>
