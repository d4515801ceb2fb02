<?xml version="1.0"?>
<!-- A planar double pendulum (links 0.5 m, 1 kg point-like masses at the tips), both joints actuated. -->
<robot name="toy_pendulum">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.3" upper="6.3" effort="50" velocity="20"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0 0 -0.5"/><mass value="1.0"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.25"/><geometry><cylinder radius="0.02" length="0.5"/></geometry></visual>
  </link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 -0.5"/><axis xyz="0 1 0"/>
    <limit lower="-6.3" upper="6.3" effort="50" velocity="20"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0 0 -0.5"/><mass value="1.0"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.25"/><geometry><cylinder radius="0.02" length="0.5"/></geometry></visual>
  </link>
  <transmission name="t1"><type>transmission_interface/SimpleTransmission</type><joint name="j1"/></transmission>
  <transmission name="t2"><type>transmission_interface/SimpleTransmission</type><joint name="j2"/></transmission>
  <task_frame link="l2" type="position"/>
</robot>
