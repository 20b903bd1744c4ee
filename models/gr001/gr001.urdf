<?xml version="1.0"?>
<!-- GR-001-class small humanoid (HPI Japan GR-001 / Kondo KHR-3 size), 20 DOF.
     Approximate model for pedi_opt (paper: Cisneros, Yokoi, Yoshida, "Impulsive pedipulation").
     Dimensions, masses and limits are documented with their sources in README.md.
     Inertias: solid-box formulas about the link COM.  Units: m, kg, rad, N.m, rad/s. -->
<robot name="gr001">
  <link name="waist">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="3.4800e-05" ixy="0" ixz="0" iyy="2.5633e-05" iyz="0" izz="5.0833e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.06 0.024"/></geometry>
      <material name="waist_mat"><color rgba="0.1 0.2 0.7 1"/></material>
    </visual>
  </link>
  <link name="torso">
    <inertial>
      <origin xyz="-0.003 0 0.0255" rpy="0 0 0"/>
      <mass value="0.28"/>
      <inertia ixx="1.9194e-04" ixy="0" ixz="0" iyy="1.0794e-04" iyz="0" izz="1.7850e-04"/>
    </inertial>
    <visual>
      <origin xyz="-0.003 0 0.0255" rpy="0 0 0"/>
      <geometry><box size="0.045 0.075 0.051"/></geometry>
      <material name="torso_mat"><color rgba="0.1 0.2 0.7 1"/></material>
    </visual>
  </link>
  <link name="head">
    <inertial>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="2.5417e-06" ixy="0" ixz="0" iyy="2.5417e-06" iyz="0" izz="3.0000e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0125" rpy="0 0 0"/>
      <geometry><box size="0.03 0.03 0.025"/></geometry>
      <material name="head_mat"><color rgba="0.9 0.9 0.9 1"/></material>
    </visual>
  </link>
  <link name="l_shoulder_link">
    <inertial>
      <origin xyz="0 0.01 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="3.2500e-06" ixy="0" ixz="0" iyy="3.2500e-06" iyz="0" izz="2.0000e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0.01 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.02 0.03"/></geometry>
      <material name="l_shoulder_link_mat"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
  </link>
  <link name="l_upper_arm_link">
    <inertial>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="6.0625e-06" ixy="0" ixz="0" iyy="6.0625e-06" iyz="0" izz="2.0000e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <geometry><box size="0.02 0.02 0.045"/></geometry>
      <material name="l_upper_arm_link_mat"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
  </link>
  <link name="l_forearm_link">
    <inertial>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="2.9362e-06" ixy="0" ixz="0" iyy="2.9362e-06" iyz="0" izz="8.1000e-07"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.045"/></geometry>
      <material name="l_forearm_link_mat"><color rgba="0.9 0.9 0.9 1"/></material>
    </visual>
  </link>
  <link name="l_hip_yaw_link">
    <inertial>
      <origin xyz="0 0 -0.008" rpy="0 0 0"/>
      <mass value="0.028"/>
      <inertia ixx="1.5307e-06" ixy="0" ixz="0" iyy="2.0557e-06" iyz="0" izz="2.3917e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.008" rpy="0 0 0"/>
      <geometry><box size="0.025 0.02 0.016"/></geometry>
      <material name="l_hip_yaw_link_mat"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
  </link>
  <link name="l_hip_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.028"/>
      <inertia ixx="2.3917e-06" ixy="0" ixz="0" iyy="1.8667e-06" iyz="0" izz="2.3917e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.025 0.02"/></geometry>
      <material name="l_hip_roll_link_mat"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
  </link>
  <link name="l_thigh_link">
    <inertial>
      <origin xyz="0 0 -0.028" rpy="0 0 0"/>
      <mass value="0.035"/>
      <inertia ixx="1.1772e-05" ixy="0" ixz="0" iyy="1.0827e-05" iyz="0" izz="4.3050e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.028" rpy="0 0 0"/>
      <geometry><box size="0.024 0.03 0.056"/></geometry>
      <material name="l_thigh_link_mat"><color rgba="0.9 0.9 0.9 1"/></material>
    </visual>
  </link>
  <link name="l_shin_link">
    <inertial>
      <origin xyz="0 0 -0.028" rpy="0 0 0"/>
      <mass value="0.035"/>
      <inertia ixx="1.1772e-05" ixy="0" ixz="0" iyy="1.0827e-05" iyz="0" izz="4.3050e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.028" rpy="0 0 0"/>
      <geometry><box size="0.024 0.03 0.056"/></geometry>
      <material name="l_shin_link_mat"><color rgba="0.9 0.9 0.9 1"/></material>
    </visual>
  </link>
  <link name="l_ankle_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.028"/>
      <inertia ixx="1.8667e-06" ixy="0" ixz="0" iyy="2.3917e-06" iyz="0" izz="2.3917e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.025 0.02 0.02"/></geometry>
      <material name="l_ankle_link_mat"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
  </link>
  <link name="l_foot_link">
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="2.2533e-06" ixy="0" ixz="0" iyy="6.5202e-06" iyz="0" izz="8.1202e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <geometry><box size="0.06096 0.034 0.004"/></geometry>
      <material name="l_foot_link_mat"><color rgba="0.8 0.1 0.1 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 -0.0165" rpy="0 0 0"/>
      <geometry><box size="0.02 0.02 0.013"/></geometry>
      <material name="l_foot_link_mat"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <geometry><box size="0.06096 0.034 0.004"/></geometry>
    </collision>
  </link>
  <link name="l_sole">
  </link>
  <link name="l_toe">
  </link>
  <link name="r_shoulder_link">
    <inertial>
      <origin xyz="0 -0.01 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="3.2500e-06" ixy="0" ixz="0" iyy="3.2500e-06" iyz="0" izz="2.0000e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.01 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.02 0.03"/></geometry>
      <material name="r_shoulder_link_mat"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
  </link>
  <link name="r_upper_arm_link">
    <inertial>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="6.0625e-06" ixy="0" ixz="0" iyy="6.0625e-06" iyz="0" izz="2.0000e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <geometry><box size="0.02 0.02 0.045"/></geometry>
      <material name="r_upper_arm_link_mat"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
  </link>
  <link name="r_forearm_link">
    <inertial>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="2.9362e-06" ixy="0" ixz="0" iyy="2.9362e-06" iyz="0" izz="8.1000e-07"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.045"/></geometry>
      <material name="r_forearm_link_mat"><color rgba="0.9 0.9 0.9 1"/></material>
    </visual>
  </link>
  <link name="r_hip_yaw_link">
    <inertial>
      <origin xyz="0 0 -0.008" rpy="0 0 0"/>
      <mass value="0.028"/>
      <inertia ixx="1.5307e-06" ixy="0" ixz="0" iyy="2.0557e-06" iyz="0" izz="2.3917e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.008" rpy="0 0 0"/>
      <geometry><box size="0.025 0.02 0.016"/></geometry>
      <material name="r_hip_yaw_link_mat"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
  </link>
  <link name="r_hip_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.028"/>
      <inertia ixx="2.3917e-06" ixy="0" ixz="0" iyy="1.8667e-06" iyz="0" izz="2.3917e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.025 0.02"/></geometry>
      <material name="r_hip_roll_link_mat"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
  </link>
  <link name="r_thigh_link">
    <inertial>
      <origin xyz="0 0 -0.028" rpy="0 0 0"/>
      <mass value="0.035"/>
      <inertia ixx="1.1772e-05" ixy="0" ixz="0" iyy="1.0827e-05" iyz="0" izz="4.3050e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.028" rpy="0 0 0"/>
      <geometry><box size="0.024 0.03 0.056"/></geometry>
      <material name="r_thigh_link_mat"><color rgba="0.9 0.9 0.9 1"/></material>
    </visual>
  </link>
  <link name="r_shin_link">
    <inertial>
      <origin xyz="0 0 -0.028" rpy="0 0 0"/>
      <mass value="0.035"/>
      <inertia ixx="1.1772e-05" ixy="0" ixz="0" iyy="1.0827e-05" iyz="0" izz="4.3050e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.028" rpy="0 0 0"/>
      <geometry><box size="0.024 0.03 0.056"/></geometry>
      <material name="r_shin_link_mat"><color rgba="0.9 0.9 0.9 1"/></material>
    </visual>
  </link>
  <link name="r_ankle_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.028"/>
      <inertia ixx="1.8667e-06" ixy="0" ixz="0" iyy="2.3917e-06" iyz="0" izz="2.3917e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.025 0.02 0.02"/></geometry>
      <material name="r_ankle_link_mat"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
  </link>
  <link name="r_foot_link">
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="2.2533e-06" ixy="0" ixz="0" iyy="6.5202e-06" iyz="0" izz="8.1202e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <geometry><box size="0.06096 0.034 0.004"/></geometry>
      <material name="r_foot_link_mat"><color rgba="0.8 0.1 0.1 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 -0.0165" rpy="0 0 0"/>
      <geometry><box size="0.02 0.02 0.013"/></geometry>
      <material name="r_foot_link_mat"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <geometry><box size="0.06096 0.034 0.004"/></geometry>
    </collision>
  </link>
  <link name="r_sole">
  </link>
  <link name="r_toe">
  </link>
  <joint name="waist_yaw_joint" type="revolute">
    <parent link="waist"/>
    <child link="torso"/>
    <origin xyz="0 0 0.012" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.57" upper="1.57" effort="0.49" velocity="6.54"/>
  </joint>
  <joint name="neck_yaw_joint" type="revolute">
    <parent link="torso"/>
    <child link="head"/>
    <origin xyz="0 0 0.051" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.57" upper="1.57" effort="0.49" velocity="6.54"/>
  </joint>
  <joint name="l_shoulder_pitch_joint" type="revolute">
    <parent link="torso"/>
    <child link="l_shoulder_link"/>
    <origin xyz="0 0.0475 0.045" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="0.49" velocity="6.54"/>
  </joint>
  <joint name="l_shoulder_roll_joint" type="revolute">
    <parent link="l_shoulder_link"/>
    <child link="l_upper_arm_link"/>
    <origin xyz="0 0.02 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="3" effort="0.49" velocity="6.54"/>
  </joint>
  <joint name="l_elbow_joint" type="revolute">
    <parent link="l_upper_arm_link"/>
    <child link="l_forearm_link"/>
    <origin xyz="0 0 -0.045" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="0.1" effort="0.49" velocity="6.54"/>
  </joint>
  <joint name="l_hip_yaw_joint" type="revolute">
    <parent link="waist"/>
    <child link="l_hip_yaw_link"/>
    <origin xyz="0 0.0196 -0.012" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="0.637" velocity="9.52"/>
  </joint>
  <joint name="l_hip_roll_joint" type="revolute">
    <parent link="l_hip_yaw_link"/>
    <child link="l_hip_roll_link"/>
    <origin xyz="0 0 -0.016" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="1.2" effort="0.637" velocity="9.52"/>
  </joint>
  <joint name="l_hip_pitch_joint" type="revolute">
    <parent link="l_hip_roll_link"/>
    <child link="l_thigh_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="0.8" effort="0.637" velocity="9.52"/>
  </joint>
  <joint name="l_knee_joint" type="revolute">
    <parent link="l_thigh_link"/>
    <child link="l_shin_link"/>
    <origin xyz="0 0 -0.056" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="2.6" effort="0.637" velocity="9.52"/>
  </joint>
  <joint name="l_ankle_pitch_joint" type="revolute">
    <parent link="l_shin_link"/>
    <child link="l_ankle_link"/>
    <origin xyz="0 0 -0.056" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.4" upper="1" effort="0.637" velocity="9.52"/>
  </joint>
  <joint name="l_ankle_roll_joint" type="revolute">
    <parent link="l_ankle_link"/>
    <child link="l_foot_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.7" upper="0.7" effort="0.637" velocity="9.52"/>
  </joint>
  <joint name="l_sole_joint" type="fixed">
    <parent link="l_foot_link"/>
    <child link="l_sole"/>
    <origin xyz="0 0 -0.027" rpy="0 0 0"/>
  </joint>
  <joint name="l_toe_joint" type="fixed">
    <parent link="l_sole"/>
    <child link="l_toe"/>
    <origin xyz="0.03048 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="r_shoulder_pitch_joint" type="revolute">
    <parent link="torso"/>
    <child link="r_shoulder_link"/>
    <origin xyz="0 -0.0475 0.045" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="0.49" velocity="6.54"/>
  </joint>
  <joint name="r_shoulder_roll_joint" type="revolute">
    <parent link="r_shoulder_link"/>
    <child link="r_upper_arm_link"/>
    <origin xyz="0 -0.02 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3" upper="0.3" effort="0.49" velocity="6.54"/>
  </joint>
  <joint name="r_elbow_joint" type="revolute">
    <parent link="r_upper_arm_link"/>
    <child link="r_forearm_link"/>
    <origin xyz="0 0 -0.045" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="0.1" effort="0.49" velocity="6.54"/>
  </joint>
  <joint name="r_hip_yaw_joint" type="revolute">
    <parent link="waist"/>
    <child link="r_hip_yaw_link"/>
    <origin xyz="0 -0.0196 -0.012" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="0.637" velocity="9.52"/>
  </joint>
  <joint name="r_hip_roll_joint" type="revolute">
    <parent link="r_hip_yaw_link"/>
    <child link="r_hip_roll_link"/>
    <origin xyz="0 0 -0.016" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.2" upper="0.6" effort="0.637" velocity="9.52"/>
  </joint>
  <joint name="r_hip_pitch_joint" type="revolute">
    <parent link="r_hip_roll_link"/>
    <child link="r_thigh_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="0.8" effort="0.637" velocity="9.52"/>
  </joint>
  <joint name="r_knee_joint" type="revolute">
    <parent link="r_thigh_link"/>
    <child link="r_shin_link"/>
    <origin xyz="0 0 -0.056" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="2.6" effort="0.637" velocity="9.52"/>
  </joint>
  <joint name="r_ankle_pitch_joint" type="revolute">
    <parent link="r_shin_link"/>
    <child link="r_ankle_link"/>
    <origin xyz="0 0 -0.056" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.4" upper="1" effort="0.637" velocity="9.52"/>
  </joint>
  <joint name="r_ankle_roll_joint" type="revolute">
    <parent link="r_ankle_link"/>
    <child link="r_foot_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.7" upper="0.7" effort="0.637" velocity="9.52"/>
  </joint>
  <joint name="r_sole_joint" type="fixed">
    <parent link="r_foot_link"/>
    <child link="r_sole"/>
    <origin xyz="0 0 -0.027" rpy="0 0 0"/>
  </joint>
  <joint name="r_toe_joint" type="fixed">
    <parent link="r_sole"/>
    <child link="r_toe"/>
    <origin xyz="0.03048 0 0" rpy="0 0 0"/>
  </joint>
</robot>
