<!--
  NAO V6 (SoftBank Robotics, formerly Aldebaran), right arm only: torso -> r_gripper, 5 revolute joints.
  Kinematics follow the public description ros-naoqi/nao_robot, nao_description urdf/naoV50_generated_urdf/nao.urdf
  (BSD-3-Clause); the V6 arm is kinematically identical to V5. Joint origins, axes, position limits and
  velocity limits were re-typed from that description; this file is written from scratch and shares no text
  with it. Frame convention: torso x forward, y left, z up; every joint origin has rpy = 0, so at q = 0 each
  link frame is parallel to the torso frame and the arm points straight forward.
  Note: Aldebaran's names do not match the axes (RElbowYaw turns about x, along the upper arm).
  ESTIMATES (not from the source): every mass and inertia (each link taken as a solid cylinder, sphere or
  box of the size drawn here, masses 0.1-0.3 kg per arm link, torso 1.05 kg), every effort (order of the
  NAO arm actuators' torque, about 1-2 N m for shoulder/elbow, 0.4 N m for the wrist), the joint damping,
  and all visual/collision primitives (no meshes).
-->
<robot name="nao_v6_right_arm">
  <material name="nao_white"><color rgba="0.95 0.95 0.95 1"/></material>
  <material name="nao_grey"><color rgba="0.45 0.45 0.5 1"/></material>
  <material name="nao_orange"><color rgba="1 0.55 0.1 1"/></material>

  <!-- torso: the arm's base frame; drawn as a box whose top corner meets the shoulder -->
  <link name="torso">
    <inertial>
      <!-- estimate: torso as a solid box 0.08 0.16 0.14 m, 1.05 kg -->
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="1.05"/>
      <inertia ixx="0.003955" ixy="0" ixz="0" iyy="0.002275" iyz="0" izz="0.0028"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><box size="0.08 0.16 0.14"/></geometry>
      <material name="nao_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><box size="0.08 0.16 0.14"/></geometry>
    </collision>
  </link>

  <!-- effort is an estimate -->
  <joint name="RShoulderPitch" type="revolute">
    <parent link="torso"/>
    <child link="RShoulder"/>
    <origin xyz="0 -0.098 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.08567" upper="2.08567" velocity="8.26797" effort="1.3"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <!-- RShoulder: zero-length link between the two shoulder joints -->
  <link name="RShoulder">
    <inertial>
      <!-- estimate: shoulder pitch housing as a solid sphere r=0.025 m, 0.1 kg -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="2.5e-05" ixy="0" ixz="0" iyy="2.5e-05" iyz="0" izz="2.5e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="nao_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
    </collision>
  </link>

  <!-- effort is an estimate -->
  <joint name="RShoulderRoll" type="revolute">
    <parent link="RShoulder"/>
    <child link="RBicep"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.32645" upper="0.314159" velocity="7.19407" effort="1.8"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="RBicep">
    <inertial>
      <!-- estimate: upper arm as a solid cylinder r=0.02 m, l=0.106066 m, 0.16 kg; principal axes along the cylinder -->
      <origin xyz="0.0525 -0.0075 0" rpy="0 1.570796326795 -0.141897054604"/>
      <mass value="0.16"/>
      <inertia ixx="0.000166" ixy="0" ixz="0" iyy="0.000166" iyz="0" izz="3.2e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0525 -0.0075 0" rpy="0 1.570796326795 -0.141897054604"/>
      <geometry><cylinder radius="0.02" length="0.106066017"/></geometry>
      <material name="nao_white"/>
    </visual>
    <collision>
      <origin xyz="0.0525 -0.0075 0" rpy="0 1.570796326795 -0.141897054604"/>
      <geometry><cylinder radius="0.02" length="0.106066017"/></geometry>
    </collision>
  </link>

  <!-- effort is an estimate; axis x = along the upper arm at q = 0 -->
  <joint name="RElbowYaw" type="revolute">
    <parent link="RBicep"/>
    <child link="RElbow"/>
    <origin xyz="0.105 -0.015 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.08567" upper="2.08567" velocity="8.26797" effort="1.5"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <!-- RElbow: zero-length link between the two elbow joints -->
  <link name="RElbow">
    <inertial>
      <!-- estimate: elbow housing as a solid sphere r=0.022 m, 0.1 kg -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1.936e-05" ixy="0" ixz="0" iyy="1.936e-05" iyz="0" izz="1.936e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.022"/></geometry>
      <material name="nao_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.022"/></geometry>
    </collision>
  </link>

  <!-- effort is an estimate -->
  <joint name="RElbowRoll" type="revolute">
    <parent link="RElbow"/>
    <child link="RForeArm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0349066" upper="1.54462" velocity="7.19407" effort="1.5"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>
  <link name="RForeArm">
    <inertial>
      <!-- estimate: forearm as a solid cylinder r=0.018 m, l=0.05595 m, 0.12 kg -->
      <origin xyz="0.027975 0 0" rpy="0 0 0"/>
      <mass value="0.12"/>
      <inertia ixx="1.944e-05" ixy="0" ixz="0" iyy="4.102e-05" iyz="0" izz="4.102e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.027975 0 0" rpy="0 1.570796326795 0"/>
      <geometry><cylinder radius="0.018" length="0.05595"/></geometry>
      <material name="nao_white"/>
    </visual>
    <collision>
      <origin xyz="0.027975 0 0" rpy="0 1.570796326795 0"/>
      <geometry><cylinder radius="0.018" length="0.05595"/></geometry>
    </collision>
  </link>

  <!-- effort is an estimate; axis x = along the forearm at q = 0 -->
  <joint name="RWristYaw" type="revolute">
    <parent link="RForeArm"/>
    <child link="r_wrist"/>
    <origin xyz="0.05595 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.82387" upper="1.82387" velocity="24.6229" effort="0.4"/>
    <dynamics damping="0.005" friction="0"/>
  </joint>
  <link name="r_wrist">
    <inertial>
      <!-- estimate: wrist and hand as a solid cylinder r=0.016 m, l=0.059047 m, 0.18 kg; principal axes along the cylinder -->
      <origin xyz="0.028875 0 -0.006155" rpy="0 1.780813285098 0"/>
      <mass value="0.18"/>
      <inertia ixx="6.382e-05" ixy="0" ixz="0" iyy="6.382e-05" iyz="0" izz="2.304e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.028875 0 -0.006155" rpy="0 1.780813285098 0"/>
      <geometry><cylinder radius="0.016" length="0.059047427"/></geometry>
      <material name="nao_white"/>
    </visual>
    <collision>
      <origin xyz="0.028875 0 -0.006155" rpy="0 1.780813285098 0"/>
      <geometry><cylinder radius="0.016" length="0.059047427"/></geometry>
    </collision>
  </link>

  <!-- fixed end-effector offset (the hand's opening is not modelled) -->
  <joint name="r_wrist_to_r_gripper" type="fixed">
    <parent link="r_wrist"/>
    <child link="r_gripper"/>
    <origin xyz="0.05775 0 -0.01231" rpy="0 0 0"/>
  </joint>
  <!-- r_gripper: end-effector frame (hand centre), fixed to r_wrist -->
  <link name="r_gripper">
    <inertial>
      <!-- estimate: end-effector marker as a solid box 0.02 0.02 0.02 m, 0.01 kg -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="6.667e-07" ixy="0" ixz="0" iyy="6.667e-07" iyz="0" izz="6.667e-07"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.02 0.02"/></geometry>
      <material name="nao_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.02 0.02"/></geometry>
    </collision>
  </link>

</robot>
