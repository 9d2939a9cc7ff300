<!--
  Yaskawa MOTOMAN MH5, 6-DoF industrial arm: base_link -> link_t (flange).
  Kinematics follow the public description ros-industrial/motoman, motoman_mh5_support urdf/mh5.urdf (BSD).
  Joint origins, axes (four of them negative, kept as in the source), position limits and velocity limits
  were re-typed from that description; this file is written from scratch and shares no text with it. Every
  joint origin has rpy = 0. link_t is the documented flange frame; tool0 is an extra fixed frame coincident
  with link_t (zero offset, identity rotation) so a ROS-Industrial-style tip name exists.
  ESTIMATES (not from the source): every mass and inertia (links as solid cylinders/spheres of the drawn size,
  2-7 kg per link, about 27 kg in total), the efforts of joint_s/l/u (sized from the gravity torque of the
  estimated masses plus the 5 kg payload), the efforts of joint_r/b/t (11.8 / 9.8 / 5.9 N m, the size of the
  MH5's allowable wrist moments, unverified), the joint damping, and all visual/collision primitives (no meshes).
-->
<robot name="motoman_mh5">
  <material name="mh5_blue"><color rgba="0.1 0.3 0.75 1"/></material>
  <material name="mh5_white"><color rgba="0.93 0.93 0.93 1"/></material>
  <material name="mh5_dark"><color rgba="0.2 0.2 0.22 1"/></material>
  <material name="mh5_orange"><color rgba="1 0.55 0.1 1"/></material>

  <link name="base_link">
    <inertial>
      <!-- estimate: base as a solid cylinder r=0.09 m, l=0.199 m, 7 kg -->
      <origin xyz="0 0 0.0995" rpy="0 0 0"/>
      <mass value="7"/>
      <inertia ixx="0.03728" ixy="0" ixz="0" iyy="0.03728" iyz="0" izz="0.02835"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0995" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.199"/></geometry>
      <material name="mh5_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0995" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.199"/></geometry>
    </collision>
  </link>

  <!-- effort is an estimate -->
  <joint name="joint_s" type="revolute">
    <parent link="base_link"/>
    <child link="link_s"/>
    <origin xyz="0 0 0.199" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9671" upper="2.9671" velocity="2.96" effort="100"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="link_s">
    <inertial>
      <!-- estimate: S turret as a solid cylinder r=0.065 m, l=0.157813 m, 6 kg; principal axes along the cylinder -->
      <origin xyz="0.044 0 0.0655" rpy="0 0.591517527561 0"/>
      <mass value="6"/>
      <inertia ixx="0.01879" ixy="0" ixz="0" iyy="0.01879" iyz="0" izz="0.01268"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.085"/></geometry>
      <material name="mh5_blue"/>
    </visual>
    <visual>
      <origin xyz="0.044 0 0.0655" rpy="0 0.591517527561 0"/>
      <geometry><cylinder radius="0.065" length="0.157813181"/></geometry>
      <material name="mh5_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.085"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.044 0 0.0655" rpy="0 0.591517527561 0"/>
      <geometry><cylinder radius="0.065" length="0.157813181"/></geometry>
    </collision>
  </link>

  <!-- effort is an estimate -->
  <joint name="joint_l" type="revolute">
    <parent link="link_s"/>
    <child link="link_l"/>
    <origin xyz="0.088 0 0.131" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.1345" upper="2.618" velocity="2.96" effort="160"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="link_l">
    <inertial>
      <!-- estimate: L arm as a solid cylinder r=0.05 m, l=0.31 m, 5 kg -->
      <origin xyz="0 0 0.155" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.04317" ixy="0" ixz="0" iyy="0.04317" iyz="0" izz="0.00625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.065"/></geometry>
      <material name="mh5_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.155" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.31"/></geometry>
      <material name="mh5_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.065"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.155" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.31"/></geometry>
    </collision>
  </link>

  <!-- effort is an estimate; negative axis as in the source -->
  <joint name="joint_u" type="revolute">
    <parent link="link_l"/>
    <child link="link_u"/>
    <origin xyz="0 0 0.31" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.0122" upper="3.2218" velocity="2.96" effort="70"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="link_u">
    <inertial>
      <!-- estimate: U housing as a solid cylinder r=0.05 m, l=0.08188 m, 4 kg; principal axes along the cylinder -->
      <origin xyz="0.03575 0 0.01995" rpy="0 1.061799841289 0"/>
      <mass value="4"/>
      <inertia ixx="0.004735" ixy="0" ixz="0" iyy="0.004735" iyz="0" izz="0.005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
      <material name="mh5_blue"/>
    </visual>
    <visual>
      <origin xyz="0.03575 0 0.01995" rpy="0 1.061799841289 0"/>
      <geometry><cylinder radius="0.05" length="0.081879546"/></geometry>
      <material name="mh5_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.03575 0 0.01995" rpy="0 1.061799841289 0"/>
      <geometry><cylinder radius="0.05" length="0.081879546"/></geometry>
    </collision>
  </link>

  <!-- effort = the size of the allowable wrist moment (unverified estimate); negative axis as in the source -->
  <joint name="joint_r" type="revolute">
    <parent link="link_u"/>
    <child link="link_r"/>
    <origin xyz="0.0715 0 0.0399" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-3.3161" upper="3.3161" velocity="3.48" effort="11.8"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>
  <link name="link_r">
    <inertial>
      <!-- estimate: R forearm as a solid cylinder r=0.045 m, l=0.2335 m, 2.5 kg -->
      <origin xyz="0.11675 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.002531" ixy="0" ixz="0" iyy="0.01262" iyz="0" izz="0.01262"/>
    </inertial>
    <visual>
      <origin xyz="0.11675 0 0" rpy="0 1.570796326795 0"/>
      <geometry><cylinder radius="0.045" length="0.2335"/></geometry>
      <material name="mh5_white"/>
    </visual>
    <collision>
      <origin xyz="0.11675 0 0" rpy="0 1.570796326795 0"/>
      <geometry><cylinder radius="0.045" length="0.2335"/></geometry>
    </collision>
  </link>

  <!-- effort = the size of the allowable wrist moment (unverified estimate); negative axis as in the source -->
  <joint name="joint_b" type="revolute">
    <parent link="link_r"/>
    <child link="link_b"/>
    <origin xyz="0.2335 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.1817" upper="2.1817" velocity="3.48" effort="9.8"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>
  <link name="link_b">
    <inertial>
      <!-- estimate: B wrist as a solid cylinder r=0.035 m, l=0.0865 m, 2 kg -->
      <origin xyz="0.04325 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.001225" ixy="0" ixz="0" iyy="0.00186" iyz="0" izz="0.00186"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
      <material name="mh5_blue"/>
    </visual>
    <visual>
      <origin xyz="0.04325 0 0" rpy="0 1.570796326795 0"/>
      <geometry><cylinder radius="0.035" length="0.0865"/></geometry>
      <material name="mh5_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.04325 0 0" rpy="0 1.570796326795 0"/>
      <geometry><cylinder radius="0.035" length="0.0865"/></geometry>
    </collision>
  </link>

  <!-- effort = the size of the allowable wrist moment (unverified estimate); negative axis as in the source -->
  <joint name="joint_t" type="revolute">
    <parent link="link_b"/>
    <child link="link_t"/>
    <origin xyz="0.0865 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-6.2831" upper="6.2831" velocity="6.97" effort="5.9"/>
    <dynamics damping="0.05" friction="0"/>
  </joint>
  <!-- link_t: the flange frame (its origin is the flange face) -->
  <link name="link_t">
    <inertial>
      <!-- estimate: T flange disk as a solid cylinder r=0.032 m, l=0.01 m, 0.3 kg -->
      <origin xyz="-0.005 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0001536" ixy="0" ixz="0" iyy="7.93e-05" iyz="0" izz="7.93e-05"/>
    </inertial>
    <visual>
      <origin xyz="-0.005 0 0" rpy="0 1.570796326795 0"/>
      <geometry><cylinder radius="0.032" length="0.01"/></geometry>
      <material name="mh5_dark"/>
    </visual>
    <collision>
      <origin xyz="-0.005 0 0" rpy="0 1.570796326795 0"/>
      <geometry><cylinder radius="0.032" length="0.01"/></geometry>
    </collision>
  </link>

  <!-- fixed: tool0 coincides with the flange -->
  <joint name="link_t_to_tool0" type="fixed">
    <parent link="link_t"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <!-- tool0: coincident with link_t -->
  <link name="tool0">
    <inertial>
      <!-- estimate: tool frame marker as a solid box 0.012 0.012 0.012 m, 0.001 kg -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="2.4e-08" ixy="0" ixz="0" iyy="2.4e-08" iyz="0" izz="2.4e-08"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.012 0.012 0.012"/></geometry>
      <material name="mh5_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.012 0.012 0.012"/></geometry>
    </collision>
  </link>

</robot>
