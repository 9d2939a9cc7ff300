<?xml version="1.0"?>
<!-- Demonstrator right arm, 7 DoF: upper arm 0.316 m, forearm 0.248 m, hand 0.083 m. Written by lerobot_xekbc.kinematics.human_arm. -->
<robot name="human_arm_7dof">
  <link name="torso">
    <inertial><origin xyz="0.000000 0 0"/><mass value="1.0"/><inertia ixx="1.000e-06" ixy="0" ixz="0" iyy="1.000e-06" iyz="0" izz="1.000e-06"/></inertial>
  </link>
  <link name="shoulder_roll_link">
    <inertial><origin xyz="0.000000 0 0"/><mass value="0.05"/><inertia ixx="1.000e-06" ixy="0" ixz="0" iyy="1.000e-06" iyz="0" izz="1.000e-06"/></inertial>
  </link>
  <link name="shoulder_pitch_link">
    <inertial><origin xyz="0.000000 0 0"/><mass value="0.05"/><inertia ixx="1.000e-06" ixy="0" ixz="0" iyy="1.000e-06" iyz="0" izz="1.000e-06"/></inertial>
  </link>
  <link name="upper_arm">
    <inertial><origin xyz="0.158000 0 0"/><mass value="2.0"/><inertia ixx="2.025e-03" ixy="0" ixz="0" iyy="1.766e-02" iyz="0" izz="1.766e-02"/></inertial>
    <visual><origin xyz="0.158000 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.045" length="0.316000"/></geometry></visual>
    <collision><origin xyz="0.158000 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.045" length="0.316000"/></geometry></collision>
  </link>
  <link name="elbow_roll_link">
    <inertial><origin xyz="0.000000 0 0"/><mass value="0.05"/><inertia ixx="1.000e-06" ixy="0" ixz="0" iyy="1.000e-06" iyz="0" izz="1.000e-06"/></inertial>
  </link>
  <link name="forearm">
    <inertial><origin xyz="0.124000 0 0"/><mass value="1.2"/><inertia ixx="7.350e-04" ixy="0" ixz="0" iyy="6.518e-03" iyz="0" izz="6.518e-03"/></inertial>
    <visual><origin xyz="0.124000 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.035" length="0.248000"/></geometry></visual>
    <collision><origin xyz="0.124000 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.035" length="0.248000"/></geometry></collision>
  </link>
  <joint name="shoulder_roll" type="revolute">
    <parent link="torso"/><child link="shoulder_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1.5708" upper="1.5708" velocity="12.0" effort="60.0"/>
  </joint>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder_roll_link"/><child link="shoulder_pitch_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.7453" upper="2.618" velocity="12.0" effort="60.0"/>
  </joint>
  <joint name="shoulder_yaw" type="revolute">
    <parent link="shoulder_pitch_link"/><child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="0.8727" velocity="12.0" effort="60.0"/>
  </joint>
  <joint name="elbow_roll" type="revolute">
    <parent link="upper_arm"/><child link="elbow_roll_link"/>
    <origin xyz="0.316 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.5236" upper="2.7925" velocity="12.0" effort="60.0"/>
  </joint>
  <joint name="elbow_yaw" type="revolute">
    <parent link="elbow_roll_link"/><child link="forearm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="0.0" upper="2.618" velocity="12.0" effort="60.0"/>
  </joint>
  <link name="wrist_pitch_link">
    <inertial><origin xyz="0.000000 0 0"/><mass value="0.05"/><inertia ixx="1.000e-06" ixy="0" ixz="0" iyy="1.000e-06" iyz="0" izz="1.000e-06"/></inertial>
  </link>
  <link name="palm">
    <inertial><origin xyz="0.041500 0 0"/><mass value="0.4"/><inertia ixx="1.800e-04" ixy="0" ixz="0" iyy="3.196e-04" iyz="0" izz="3.196e-04"/></inertial>
    <visual><origin xyz="0.041500 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.03" length="0.083000"/></geometry></visual>
    <collision><origin xyz="0.041500 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.03" length="0.083000"/></geometry></collision>
  </link>
  <link name="hand">
    <inertial><origin xyz="0.000000 0 0"/><mass value="0.01"/><inertia ixx="1.000e-06" ixy="0" ixz="0" iyy="1.000e-06" iyz="0" izz="1.000e-06"/></inertial>
  </link>
  <joint name="wrist_pitch" type="revolute">
    <parent link="forearm"/><child link="wrist_pitch_link"/>
    <origin xyz="0.248 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.2217" upper="1.2217" velocity="12.0" effort="60.0"/>
  </joint>
  <joint name="wrist_yaw" type="revolute">
    <parent link="wrist_pitch_link"/><child link="palm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.5236" upper="0.3491" velocity="12.0" effort="60.0"/>
  </joint>
  <joint name="hand_fixed" type="fixed"><parent link="palm"/><child link="hand"/><origin xyz="0.083 0 0" rpy="0 0 0"/></joint>
</robot>
