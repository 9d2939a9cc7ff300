<!--
  Vstone AMIR 740, 5-DoF arm: base -> tcp.
  Kinematics follow the public description vstoneofficial/amir740_ros, amir_description amir.xacro (BSD licence per
  its package.xml). Joint origins, axes, position limits and velocity limits were re-typed from that
  description; this file is written from scratch and shares no text with it. Every joint origin has rpy = 0;
  at q = 0 the arm lies horizontal along +y at shoulder height 0.248 m, shoulder -> tcp reach 0.74 m.
  ESTIMATES (not from the source): every mass and inertia (links as solid cylinders/boxes of the drawn size,
  0.3-1 kg per link), every effort (sized from the gravity torque of the estimated masses with a 2x margin),
  the joint damping, and all visual/collision primitives (no meshes).
-->
<robot name="amir740">
  <material name="amir_white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="amir_blue"><color rgba="0.15 0.35 0.75 1"/></material>
  <material name="amir_dark"><color rgba="0.2 0.2 0.22 1"/></material>
  <material name="amir_orange"><color rgba="1 0.55 0.1 1"/></material>

  <!-- base: floor frame; pedestal up to just below Joint_1 (z 0.151) -->
  <link name="base">
    <inertial>
      <!-- estimate: pedestal as a solid cylinder r=0.07 m, l=0.141 m, 1 kg -->
      <origin xyz="0 0 0.0705" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.002882" ixy="0" ixz="0" iyy="0.002882" iyz="0" izz="0.00245"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0705" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.141"/></geometry>
      <material name="amir_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0705" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.141"/></geometry>
    </collision>
  </link>

  <!-- fixed: shoulder height -->
  <joint name="base_to_link0" type="fixed">
    <parent link="base"/>
    <child link="link0"/>
    <origin xyz="0 0 0.248" rpy="0 0 0"/>
  </joint>
  <!-- link0: fixed frame at shoulder height; carries the turntable plate under Joint_1 -->
  <link name="link0">
    <inertial>
      <!-- estimate: turntable plate as a solid cylinder r=0.06 m, l=0.01 m, 0.3 kg -->
      <origin xyz="0 -0.001523 -0.102" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0002725" ixy="0" ixz="0" iyy="0.0002725" iyz="0" izz="0.00054"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.001523 -0.102" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.01"/></geometry>
      <material name="amir_dark"/>
    </visual>
    <collision>
      <origin xyz="0 -0.001523 -0.102" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.01"/></geometry>
    </collision>
  </link>

  <!-- base yaw; effort is an estimate -->
  <joint name="Joint_1" type="revolute">
    <parent link="link0"/>
    <child link="link1"/>
    <origin xyz="0 -0.001523 -0.097" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" velocity="1" effort="10"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="link1">
    <inertial>
      <!-- estimate: turret as a solid cylinder r=0.04 m, l=0.097 m, 0.6 kg -->
      <origin xyz="0 0 0.0485" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0007104" ixy="0" ixz="0" iyy="0.0007104" iyz="0" izz="0.00048"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0485" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.097"/></geometry>
      <material name="amir_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0485" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.097"/></geometry>
    </collision>
  </link>

  <!-- shoulder pitch (0 = horizontal, positive lifts the arm); effort is an estimate -->
  <joint name="Joint_2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.097" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="2.356194" velocity="1" effort="20"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="link2">
    <inertial>
      <!-- estimate: upper arm as a solid cylinder r=0.03 m, l=0.31 m, 1 kg -->
      <origin xyz="0 0.155 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.008233" ixy="0" ixz="0" iyy="0.00045" iyz="0" izz="0.008233"/>
    </inertial>
    <visual>
      <origin xyz="0 0.155 0" rpy="1.570796326795 0 0"/>
      <geometry><cylinder radius="0.03" length="0.31"/></geometry>
      <material name="amir_white"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="amir_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0.155 0" rpy="1.570796326795 0 0"/>
      <geometry><cylinder radius="0.03" length="0.31"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
  </link>

  <!-- elbow (0 = straight, negative bends the forearm down); effort is an estimate -->
  <joint name="Joint_3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0.31 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.792527" upper="0" velocity="1" effort="10"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="link3">
    <inertial>
      <!-- estimate: forearm as a solid cylinder r=0.025 m, l=0.31 m, 0.7 kg -->
      <origin xyz="0 0.155 0" rpy="0 0 0"/>
      <mass value="0.7"/>
      <inertia ixx="0.005715" ixy="0" ixz="0" iyy="0.0002187" iyz="0" izz="0.005715"/>
    </inertial>
    <visual>
      <origin xyz="0 0.155 0" rpy="1.570796326795 0 0"/>
      <geometry><cylinder radius="0.025" length="0.31"/></geometry>
      <material name="amir_white"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="amir_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0.155 0" rpy="1.570796326795 0 0"/>
      <geometry><cylinder radius="0.025" length="0.31"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>

  <!-- wrist pitch; effort is an estimate -->
  <joint name="Joint_4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0.31 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.094395" upper="1.308997" velocity="1" effort="4"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="link4">
    <inertial>
      <!-- estimate: wrist pitch link as a solid cylinder r=0.025 m, l=0.0405 m, 0.3 kg -->
      <origin xyz="0 0.02025 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="8.788e-05" ixy="0" ixz="0" iyy="9.375e-05" iyz="0" izz="8.788e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0.02025 0" rpy="1.570796326795 0 0"/>
      <geometry><cylinder radius="0.025" length="0.0405"/></geometry>
      <material name="amir_white"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="amir_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0.02025 0" rpy="1.570796326795 0 0"/>
      <geometry><cylinder radius="0.025" length="0.0405"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
  </link>

  <!-- wrist roll about the arm axis; effort is an estimate -->
  <joint name="Joint_5" type="revolute">
    <parent link="link4"/>
    <child link="gripper_base"/>
    <origin xyz="0 0.0405 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.75762" upper="2.75762" velocity="2" effort="2"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <!-- gripper_base: after the wrist roll Joint_5; the gripper body reaches the tcp -->
  <link name="gripper_base">
    <inertial>
      <!-- estimate: gripper as a solid box 0.06 0.0795 0.03 m, 0.3 kg -->
      <origin xyz="0 0.03975 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0001805" ixy="0" ixz="0" iyy="0.0001125" iyz="0" izz="0.000248"/>
    </inertial>
    <visual>
      <origin xyz="0 0.03975 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.0795 0.03"/></geometry>
      <material name="amir_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0.03975 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.0795 0.03"/></geometry>
    </collision>
  </link>

  <!-- fixed: tool centre point -->
  <joint name="gripper_base_to_tcp" type="fixed">
    <parent link="gripper_base"/>
    <child link="tcp"/>
    <origin xyz="0 0.0795 0" rpy="0 0 0"/>
  </joint>
  <!-- tcp: tool centre point, the end-effector frame -->
  <link name="tcp">
    <inertial>
      <!-- estimate: tool point marker as a solid sphere r=0.008 m, 0.01 kg -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="2.56e-07" ixy="0" ixz="0" iyy="2.56e-07" iyz="0" izz="2.56e-07"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="amir_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>

</robot>
