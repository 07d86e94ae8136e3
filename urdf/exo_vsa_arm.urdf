<?xml version="1.0"?>
<!-- Every mass, length and limit and its source: exo_vsa/robot/__init__.py docstring for every figure and its source. -->
<robot name="exo_vsa_arm">
  <material name="exo_grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="vsa_blue"><color rgba="0.1 0.3 0.8 1"/></material>
  <material name="cuff_black"><color rgba="0.1 0.1 0.1 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="-0.12 0 0.05" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
    <visual>
      <origin xyz="-0.15 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.06 0.30 0.40"/></geometry>
      <material name="exo_grey"/>
    </visual>
  </link>
  <joint name="shoulder_abduction_actuator_joint" type="fixed">
    <parent link="base_link"/>
    <child link="shoulder_abduction_actuator"/>
    <origin xyz="-0.10 0 0" rpy="0 0 0"/>
  </joint>
  <link name="shoulder_abduction_actuator">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.01"/>
      <inertia ixx="0.0025125" ixy="0" ixz="0" iyy="0.002077" iyz="0" izz="0.002077"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.05" length="0.07"/></geometry>
      <material name="vsa_blue"/>
    </visual>
  </link>
  <joint name="shoulder_abduction" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_abduction_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.523599" upper="3.141593" effort="55.7" velocity="4.502949"/>
  </joint>
  <link name="shoulder_abduction_link">
    <inertial>
      <origin xyz="-0.05 -0.06 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0004"/>
    </inertial>
    <visual>
      <origin xyz="-0.05 -0.12 0" rpy="0 0 0"/>
      <geometry><box size="0.10 0.02 0.04"/></geometry>
      <material name="exo_grey"/>
    </visual>
  </link>
  <joint name="shoulder_flexion_actuator_joint" type="fixed">
    <parent link="shoulder_abduction_link"/>
    <child link="shoulder_flexion_actuator"/>
    <origin xyz="0 -0.12 0" rpy="0 0 0"/>
  </joint>
  <link name="shoulder_flexion_actuator">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.01"/>
      <inertia ixx="0.002077" ixy="0" ixz="0" iyy="0.0025125" iyz="0" izz="0.002077"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.570796 0 0"/>
      <geometry><cylinder radius="0.05" length="0.07"/></geometry>
      <material name="vsa_blue"/>
    </visual>
  </link>
  <joint name="shoulder_flexion" type="revolute">
    <parent link="shoulder_abduction_link"/>
    <child link="shoulder_flexion_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.047198" upper="3.141593" effort="55.7" velocity="4.502949"/>
  </joint>
  <link name="shoulder_flexion_link">
    <inertial>
      <origin xyz="0 -0.09 0.04" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0004"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.10 0.04" rpy="0 0 0"/>
      <geometry><box size="0.04 0.02 0.10"/></geometry>
      <material name="exo_grey"/>
    </visual>
  </link>
  <joint name="shoulder_rotation_actuator_joint" type="fixed">
    <parent link="shoulder_flexion_link"/>
    <child link="shoulder_rotation_actuator"/>
    <origin xyz="0 -0.09 0.08" rpy="0 0 0"/>
  </joint>
  <link name="shoulder_rotation_actuator">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.01"/>
      <inertia ixx="0.002077" ixy="0" ixz="0" iyy="0.002077" iyz="0" izz="0.0025125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.07"/></geometry>
      <material name="vsa_blue"/>
    </visual>
  </link>
  <joint name="shoulder_rotation" type="revolute">
    <parent link="shoulder_flexion_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.570796" upper="1.221730" effort="55.7" velocity="4.502949"/>
  </joint>
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="0 -0.07 -0.1445" rpy="0 0 0"/>
      <mass value="0.45"/>
      <inertia ixx="0.00315735" ixy="0" ixz="0" iyy="0.00315735" iyz="0" izz="5.0625e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.07 -0.1445" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.289"/></geometry>
      <material name="exo_grey"/>
    </visual>
  </link>
  <joint name="upper_arm_cuff_joint" type="fixed">
    <parent link="upper_arm_link"/>
    <child link="upper_arm_cuff"/>
    <origin xyz="0 0 -0.1445" rpy="0 0 0"/>
  </joint>
  <link name="upper_arm_cuff">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.000453125" ixy="0" ixz="0" iyy="0.000453125" iyz="0" izz="0.00075625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.06"/></geometry>
      <material name="cuff_black"/>
    </visual>
  </link>
  <joint name="elbow_actuator_joint" type="fixed">
    <parent link="upper_arm_link"/>
    <child link="elbow_actuator"/>
    <origin xyz="0 -0.10 -0.289" rpy="0 0 0"/>
  </joint>
  <link name="elbow_actuator">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.01"/>
      <inertia ixx="0.002077" ixy="0" ixz="0" iyy="0.0025125" iyz="0" izz="0.002077"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.570796 0 0"/>
      <geometry><cylinder radius="0.05" length="0.07"/></geometry>
      <material name="vsa_blue"/>
    </visual>
  </link>
  <joint name="elbow_flexion" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0 0 -0.289" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.000000" upper="2.617994" effort="55.7" velocity="4.502949"/>
  </joint>
  <link name="forearm_link">
    <inertial>
      <origin xyz="0 -0.07 -0.15" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.00226687" ixy="0" ixz="0" iyy="0.00226687" iyz="0" izz="3.375e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.07 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.3"/></geometry>
      <material name="exo_grey"/>
    </visual>
  </link>
  <joint name="forearm_cuff_joint" type="fixed">
    <parent link="forearm_link"/>
    <child link="forearm_cuff"/>
    <origin xyz="0 0 -0.18" rpy="0 0 0"/>
  </joint>
  <link name="forearm_cuff">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.000244167" ixy="0" ixz="0" iyy="0.000244167" iyz="0" izz="0.000405"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.05"/></geometry>
      <material name="cuff_black"/>
    </visual>
  </link>
  <joint name="hand_joint" type="fixed">
    <parent link="forearm_link"/>
    <child link="hand"/>
    <origin xyz="0 0 -0.46" rpy="0 0 0"/>
  </joint>
  <link name="hand"/>
  <transmission name="shoulder_abduction_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_abduction">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="shoulder_abduction_vsa">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="shoulder_flexion_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_flexion">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="shoulder_flexion_vsa">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="shoulder_rotation_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_rotation">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="shoulder_rotation_vsa">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="elbow_flexion_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="elbow_flexion">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="elbow_flexion_vsa">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
</robot>
