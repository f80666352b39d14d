<?xml version="1.0"?>
<!-- The paper's slider without its spring: a 1 kg carriage on a fixed rail, a prismatic joint
     along x with viscous damping c = 5 N*s/m, contact friction and an actuator. The plant of the
     `damper` model (models/scenarios/damper.toml), whose output is the carriage's velocity. -->
<robot name="free_slider">
  <link name="rail">
    <visual>
      <origin xyz="0 0 -0.05"/>
      <geometry><box size="2.0 0.2 0.1"/></geometry>
    </visual>
    <collision>
      <!-- top face at z = 0: the ground surface the carriage rests on -->
      <origin xyz="0 0 -0.05"/>
      <geometry><box size="2.0 0.2 0.1"/></geometry>
    </collision>
  </link>
  <link name="carriage">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00104167" ixy="0" ixz="0" iyy="0.00104167" iyz="0" izz="0.00166667"/>
    </inertial>
    <visual>
      <geometry><box size="0.1 0.1 0.05"/></geometry>
    </visual>
    <collision>
      <geometry><box size="0.1 0.1 0.05"/></geometry>
    </collision>
  </link>
  <joint name="slide" type="prismatic">
    <!-- the carriage's centre sits half its height above the rail's top face -->
    <origin xyz="0 0 0.025" rpy="0 0 0"/>
    <parent link="rail"/>
    <child link="carriage"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="50" velocity="2"/>
    <dynamics damping="5"/>
  </joint>
  <ngpc_testbed>
    <coulomb_friction level="0.2"/>
    <actuator joint="slide" kt="1"/>
  </ngpc_testbed>
</robot>
