<!--
  KUKA LBR iiwa 14 R820, 7-DoF arm: iiwa_link_0 -> iiwa_link_ee (flange).
  Kinematics follow the public description in pybullet_data kuka_iiwa/model.urdf, which is the IFL-CAMP
  iiwa_stack iiwa14 description (BSD-2-Clause). That file expresses every axis as local z with rotated joint
  frames; this file uses the equivalent zero-rotation description (every origin rpy = 0, axes given in the
  base frame, A4 about -y), so at q = 0 all link frames are parallel to iiwa_link_0 and the arm stands
  vertical. Joint world positions at q = 0, axes and position limits were re-typed from that description;
  velocity limits and efforts (rated torques 320, 320, 176, 176, 110, 40, 40 N m) are from KUKA's LBR iiwa 14 R820
  datasheet. This file is written from scratch and shares no text with those sources.
  ESTIMATES: every mass and inertia (links as solid cylinders of the drawn size, about 2-4 kg per moving link,
  base 5 kg, flange 0.5 kg), the joint damping, and all visual/collision primitives (no meshes).
-->
<robot name="kuka_lbr_iiwa14_r820">
  <material name="iiwa_grey"><color rgba="0.6 0.6 0.62 1"/></material>
  <material name="iiwa_orange"><color rgba="1 0.42 0 1"/></material>
  <material name="iiwa_dark"><color rgba="0.2 0.2 0.22 1"/></material>

  <!-- iiwa_link_0: base, floor frame -->
  <link name="iiwa_link_0">
    <inertial>
      <!-- estimate: iiwa_link_0 as a solid cylinder r=0.09 m, l=0.1575 m, 5 kg -->
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.02046" ixy="0" ixz="0" iyy="0.02046" iyz="0" izz="0.02025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.1575"/></geometry>
      <material name="iiwa_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.1575"/></geometry>
    </collision>
  </link>

  <!-- A1: world position (0, 0, 0.1575) at q = 0 -->
  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/>
    <child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" velocity="1.4835" effort="320"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="iiwa_link_1">
    <inertial>
      <!-- estimate: iiwa_link_1 as a solid cylinder r=0.07 m, l=0.2025 m, 4 kg -->
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.01857" ixy="0" ixz="0" iyy="0.01857" iyz="0" izz="0.0098"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07500000000000001"/></geometry>
      <material name="iiwa_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2025"/></geometry>
      <material name="iiwa_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07500000000000001"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2025"/></geometry>
    </collision>
  </link>

  <!-- A2: world position (0, 0, 0.36) at q = 0 -->
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/>
    <child link="iiwa_link_2"/>
    <origin xyz="0 0 0.2025" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0944" upper="2.0944" velocity="1.4835" effort="320"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="iiwa_link_2">
    <inertial>
      <!-- estimate: iiwa_link_2 as a solid cylinder r=0.07 m, l=0.2045 m, 4 kg -->
      <origin xyz="0 0 0.10225" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.01884" ixy="0" ixz="0" iyy="0.01884" iyz="0" izz="0.0098"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07500000000000001"/></geometry>
      <material name="iiwa_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.10225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2045"/></geometry>
      <material name="iiwa_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07500000000000001"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.10225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2045"/></geometry>
    </collision>
  </link>

  <!-- A3: world position (0, 0, 0.5645) at q = 0 -->
  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/>
    <child link="iiwa_link_3"/>
    <origin xyz="0 0 0.2045" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" velocity="1.7453" effort="176"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="iiwa_link_3">
    <inertial>
      <!-- estimate: iiwa_link_3 as a solid cylinder r=0.065 m, l=0.2155 m, 3 kg -->
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.01478" ixy="0" ixz="0" iyy="0.01478" iyz="0" izz="0.006338"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="iiwa_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2155"/></geometry>
      <material name="iiwa_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2155"/></geometry>
    </collision>
  </link>

  <!-- A4: world position (0, 0, 0.78) at q = 0 -->
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/>
    <child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0944" upper="2.0944" velocity="1.309" effort="176"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="iiwa_link_4">
    <inertial>
      <!-- estimate: iiwa_link_4 as a solid cylinder r=0.065 m, l=0.1845 m, 2.7 kg -->
      <origin xyz="0 0 0.09225" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.01051" ixy="0" ixz="0" iyy="0.01051" iyz="0" izz="0.005704"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="iiwa_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.09225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.1845"/></geometry>
      <material name="iiwa_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.09225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.1845"/></geometry>
    </collision>
  </link>

  <!-- A5: world position (0, 0, 0.9645) at q = 0 -->
  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/>
    <child link="iiwa_link_5"/>
    <origin xyz="0 0 0.1845" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" velocity="2.2689" effort="110"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>
  <link name="iiwa_link_5">
    <inertial>
      <!-- estimate: iiwa_link_5 as a solid cylinder r=0.06 m, l=0.2155 m, 2 kg -->
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.00954" ixy="0" ixz="0" iyy="0.00954" iyz="0" izz="0.0036"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.065"/></geometry>
      <material name="iiwa_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2155"/></geometry>
      <material name="iiwa_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.065"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2155"/></geometry>
    </collision>
  </link>

  <!-- A6: world position (0, 0, 1.18) at q = 0 -->
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/>
    <child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0944" upper="2.0944" velocity="2.3562" effort="40"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>
  <link name="iiwa_link_6">
    <inertial>
      <!-- estimate: iiwa_link_6 as a solid cylinder r=0.06 m, l=0.081 m, 2 kg -->
      <origin xyz="0 0 0.0405" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.002893" ixy="0" ixz="0" iyy="0.002893" iyz="0" izz="0.0036"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.065"/></geometry>
      <material name="iiwa_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.0405" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.081"/></geometry>
      <material name="iiwa_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.065"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.0405" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.081"/></geometry>
    </collision>
  </link>

  <!-- A7: world position (0, 0, 1.261) at q = 0 -->
  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/>
    <child link="iiwa_link_7"/>
    <origin xyz="0 0 0.081" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.05433" upper="3.05433" velocity="2.3562" effort="40"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>
  <link name="iiwa_link_7">
    <inertial>
      <!-- estimate: iiwa_link_7 as a solid cylinder r=0.045 m, l=0.045 m, 0.5 kg -->
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0003375" ixy="0" ixz="0" iyy="0.0003375" iyz="0" izz="0.0005062"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.049999999999999996"/></geometry>
      <material name="iiwa_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.045"/></geometry>
      <material name="iiwa_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.049999999999999996"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.045"/></geometry>
    </collision>
  </link>

  <!-- fixed: flange, world (0, 0, 1.306) at q = 0 -->
  <joint name="iiwa_joint_ee" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="iiwa_link_ee"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <!-- iiwa_link_ee: the media flange face, 0.045 m above A7 -->
  <link name="iiwa_link_ee">
    <inertial>
      <!-- estimate: flange marker as a solid cylinder r=0.03 m, l=0.01 m, 0.01 kg -->
      <origin xyz="0 0 -0.005" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="2.333e-06" ixy="0" ixz="0" iyy="2.333e-06" iyz="0" izz="4.5e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.005" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.01"/></geometry>
      <material name="iiwa_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.005" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.01"/></geometry>
    </collision>
  </link>

</robot>
