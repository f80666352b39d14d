<?xml version="1.0"?>
<!-- A vertical linear stage: a 0.2 kg stage on a prismatic joint along z. The joint carries the
     weight (no rail contact), so gravity acts along the axis as a constant disturbance, and the
     friction is the joint's own Coulomb friction, <dynamics friction>. -->
<robot name="z_stage">
  <link name="world"/>
  <joint name="world_to_frame" type="fixed">
    <parent link="world"/>
    <child link="frame"/>
    <origin xyz="0 0 0.3"/>
  </joint>
  <link name="frame">
    <visual><geometry><box size="0.05 0.05 0.6"/></geometry></visual>
  </link>
  <link name="stage">
    <inertial>
      <mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
    <visual><geometry><box size="0.06 0.06 0.02"/></geometry></visual>
  </link>
  <joint name="z" type="prismatic">
    <parent link="frame"/>
    <child link="stage"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.2" upper="0.2" effort="20" velocity="1"/>
    <dynamics damping="1" friction="0.05"/>
  </joint>
  <ngpc_testbed>
    <cubic_spring joint="z" f1="20" f3="100000"/>
    <actuator joint="z" kt="1"/>
  </ngpc_testbed>
</robot>
