<?xml version="1.0"?>
<!-- A SCARA-like RRP arm for the ngpc testbed: two revolute joints about z (vertical axes, so
     gravity does not torque them), then a quill that slides along -z (gravity along its axis).
     Masses and sizes of a small industrial SCARA (0.65 m reach); the inertias are those of
     solid boxes and cylinders of the links' sizes, about each centre of mass. -->
<robot name="scara_rrp">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.2"/>
      <mass value="12.0"/>
      <inertia ixx="0.19" ixy="0" ixz="0" iyy="0.19" iyz="0" izz="0.06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2"/>
      <geometry><cylinder radius="0.1" length="0.4"/></geometry>
    </visual>
  </link>
  <joint name="j1" type="revolute">
    <origin xyz="0 0 0.4"/>
    <parent link="base"/>
    <child link="link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="60" velocity="6"/>
    <dynamics damping="0.5" friction="1.0"/>
  </joint>
  <link name="link1">
    <!-- 4 kg, 0.45 m x 0.1 m x 0.08 m box, its centre 0.175 m out. -->
    <inertial>
      <origin xyz="0.175 0 0.04"/>
      <mass value="4.0"/>
      <inertia ixx="0.005467" ixy="0" ixz="0" iyy="0.069633" iyz="0" izz="0.070833"/>
    </inertial>
    <visual>
      <origin xyz="0.175 0 0.04"/>
      <geometry><box size="0.45 0.1 0.08"/></geometry>
    </visual>
  </link>
  <joint name="j2" type="revolute">
    <origin xyz="0.35 0 0.08"/>
    <parent link="link1"/>
    <child link="link2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="30" velocity="6"/>
    <dynamics damping="0.3" friction="0.5"/>
  </joint>
  <link name="link2">
    <!-- 2.5 kg, 0.38 m x 0.08 m x 0.06 m box, its centre 0.15 m out. -->
    <inertial>
      <origin xyz="0.15 0 0.03"/>
      <mass value="2.5"/>
      <inertia ixx="0.002083" ixy="0" ixz="0" iyy="0.030833" iyz="0" izz="0.031417"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0.03"/>
      <geometry><box size="0.38 0.08 0.06"/></geometry>
    </visual>
  </link>
  <joint name="j3" type="prismatic">
    <origin xyz="0.3 0 0"/>
    <parent link="link2"/>
    <child link="quill"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0" upper="0.2" effort="200" velocity="1"/>
    <dynamics damping="5.0" friction="5.0"/>
  </joint>
  <link name="quill">
    <!-- 0.8 kg, a 0.3 m long cylinder of radius 0.02 m, its centre 0.05 m above the joint. -->
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="0.8"/>
      <inertia ixx="0.006080" ixy="0" ixz="0" iyy="0.006080" iyz="0" izz="0.000160"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05"/>
      <geometry><cylinder radius="0.02" length="0.3"/></geometry>
    </visual>
  </link>
</robot>
