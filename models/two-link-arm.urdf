<?xml version="1.0"?>
<!-- A vertical two-link arm for the ngpc testbed: two revolute joints about y, the links along
     x at q = 0 (horizontal), z up, so gravity acts on both joints. The inertias are those of
     solid boxes of the links' sizes (written out, about each centre of mass). -->
<robot name="two_link_arm">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.5"/>
      <mass value="5.0"/>
      <inertia ixx="0.42" ixy="0" ixz="0" iyy="0.42" iyz="0" izz="0.00625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.5"/>
      <geometry><cylinder radius="0.05" length="1.0"/></geometry>
    </visual>
  </link>
  <joint name="shoulder" type="revolute">
    <origin xyz="0 0 1.0"/>
    <parent link="base"/>
    <child link="upper_arm"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1" upper="3.1" effort="100" velocity="10"/>
    <dynamics damping="0.1" friction="0.2"/>
  </joint>
  <link name="upper_arm">
    <!-- 1 kg, 0.5 m x 0.05 m x 0.05 m box from the shoulder. -->
    <inertial>
      <origin xyz="0.25 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.000416667" ixy="0" ixz="0" iyy="0.021041667" iyz="0" izz="0.021041667"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0"/>
      <geometry><box size="0.5 0.05 0.05"/></geometry>
    </visual>
  </link>
  <joint name="elbow" type="revolute">
    <origin xyz="0.5 0 0"/>
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.8" upper="2.8" effort="50" velocity="10"/>
    <dynamics damping="0.05" friction="0.1"/>
  </joint>
  <link name="forearm">
    <!-- 0.8 kg, 0.4 m x 0.04 m x 0.04 m box from the elbow, drawn as a cylinder. -->
    <inertial>
      <origin xyz="0.2 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.000213333" ixy="0" ixz="0" iyy="0.010773333" iyz="0" izz="0.010773333"/>
    </inertial>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.4"/></geometry>
    </visual>
  </link>
</robot>
