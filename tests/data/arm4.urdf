<?xml version="1.0"?>
<!-- A 4-revolute-joint arm of primitive visuals (test fixture for exo_vsa.viz): a post, a
     shoulder with three intersecting axes (abduction x, flexion y, rotation z), an elbow (y),
     an upper arm, a forearm and a hand. Lengths [m], masses [kg]. -->
<robot name="arm4">
  <material name="grey"><color rgba="0.55 0.57 0.6 1"/></material>
  <material name="blue"><color rgba="0.2 0.4 0.85 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.15 1"/></material>
  <link name="base_link">
    <visual><origin xyz="0 0 0.02"/><geometry><box size="0.25 0.25 0.04"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0.3"/><geometry><cylinder radius="0.03" length="0.56"/></geometry><material name="grey"/></visual>
    <inertial><mass value="5"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="shoulder_abduction_link">
    <visual><geometry><sphere radius="0.05"/></geometry><material name="grey"/></visual>
    <inertial><mass value="0.3"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="shoulder_flexion_link">
    <visual><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.035" length="0.1"/></geometry><material name="blue"/></visual>
    <inertial><mass value="0.3"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="upper_arm">
    <visual><origin xyz="0.15 0 0"/><geometry><box size="0.3 0.06 0.06"/></geometry><material name="blue"/></visual>
    <inertial><origin xyz="0.15 0 0"/><mass value="1.5"/><inertia ixx="1e-3" iyy="1e-2" izz="1e-2" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="forearm">
    <visual><origin xyz="0.125 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.028" length="0.25"/></geometry><material name="orange"/></visual>
    <inertial><origin xyz="0.125 0 0"/><mass value="1.0"/><inertia ixx="1e-3" iyy="5e-3" izz="5e-3" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="hand">
    <visual><geometry><sphere radius="0.045"/></geometry><material name="orange"/></visual>
    <inertial><mass value="0.4"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="shoulder_abduction" type="revolute">
    <parent link="base_link"/><child link="shoulder_abduction_link"/>
    <origin xyz="0 0 0.6"/><axis xyz="1 0 0"/><limit lower="-1.6" upper="1.6" effort="50" velocity="3"/>
  </joint>
  <joint name="shoulder_flexion" type="revolute">
    <parent link="shoulder_abduction_link"/><child link="shoulder_flexion_link"/>
    <axis xyz="0 1 0"/><limit lower="-1.6" upper="1.6" effort="50" velocity="3"/>
  </joint>
  <joint name="shoulder_rotation" type="revolute">
    <parent link="shoulder_flexion_link"/><child link="upper_arm"/>
    <axis xyz="1 0 0"/><limit lower="-1.6" upper="1.6" effort="30" velocity="3"/>
  </joint>
  <joint name="elbow_flexion" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-2.4" upper="0.1" effort="30" velocity="3"/>
  </joint>
  <joint name="hand_joint" type="fixed">
    <parent link="forearm"/><child link="hand"/><origin xyz="0.25 0 0"/>
  </joint>
</robot>
