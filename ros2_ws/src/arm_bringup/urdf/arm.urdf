<?xml version="1.0"?>
<!--
  The three-link underactuated arm of Lai, Zhang & Wu (2011), Table 1 (arm_model preset
  lai2011_table1). Links point along +z at zero angles (upright); every joint turns about y,
  so the arm moves in the x-z plane. Joint angles are relative (joint2 is measured from link 1),
  as in arm_model and /joint_states. joint2 is passive: its effort limit is 0. The joints turn
  freely; the +-10 turn position limits only satisfy the revolute type.
  Masses (kg), lengths and centres of mass (m) and inertias about the centre of mass (kg m^2)
  are the paper's; the off-plane inertias are not in the paper and only need to be positive.
-->
<robot name="lai2011_arm">
  <material name="blue"><color rgba="0.2 0.4 0.8 1.0"/></material>
  <material name="orange"><color rgba="0.9 0.5 0.1 1.0"/></material>
  <material name="grey"><color rgba="0.5 0.5 0.5 1.0"/></material>

  <link name="base_link">
    <visual>
      <geometry><box size="0.1 0.1 0.02"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.17"/>
      <mass value="1.285"/>
      <inertia ixx="0.01218" ixy="0" ixz="0" iyy="0.01218" iyz="0" izz="0.0001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.17"/>
      <geometry><cylinder radius="0.02" length="0.34"/></geometry>
      <material name="blue"/>
    </visual>
  </link>

  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.145"/>
      <mass value="5.686"/>
      <inertia ixx="0.03985" ixy="0" ixz="0" iyy="0.03985" iyz="0" izz="0.0005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.145"/>
      <geometry><cylinder radius="0.04" length="0.29"/></geometry>
      <material name="orange"/>
    </visual>
  </link>

  <link name="link3">
    <inertial>
      <origin xyz="0 0 0.26"/>
      <mass value="2.162"/>
      <inertia ixx="0.04781" ixy="0" ixz="0" iyy="0.04781" iyz="0" izz="0.0002"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.26"/>
      <geometry><cylinder radius="0.02" length="0.52"/></geometry>
      <material name="blue"/>
    </visual>
  </link>

  <link name="tip"/>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-31.4159" upper="31.4159" effort="30" velocity="50"/>
  </joint>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.34"/>
    <axis xyz="0 1 0"/>
    <limit lower="-31.4159" upper="31.4159" effort="0" velocity="50"/>
  </joint>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.29"/>
    <axis xyz="0 1 0"/>
    <limit lower="-31.4159" upper="31.4159" effort="40" velocity="50"/>
  </joint>

  <joint name="tip_joint" type="fixed">
    <parent link="link3"/>
    <child link="tip"/>
    <origin xyz="0 0 0.52"/>
  </joint>
</robot>
