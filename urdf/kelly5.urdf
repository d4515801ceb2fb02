<?xml version="1.0"?>
<!--
  Kelly's five-link planar biped benchmark (M. Kelly, SIAM Review 59(4), 2017), parameters exactly as in
  shared/papers/walker.md.  Sagittal plane = x (forward) / z (up); every revolute joint turns about +y.

  Fixed-base chain rooted at the stance foot (the ground contact point is the origin of "ground"):
    stance_ankle (passive) -> stance tibia -> stance_knee -> stance femur -> stance_hip -> torso
                                                   torso -> swing_hip -> swing femur -> swing_knee -> swing tibia
  Joint angles are relative (child w.r.t. parent).  The stance ankle angle is the absolute angle of the
  stance tibia from vertical.  Links of the stance leg and the torso point along +z of their frames, links
  of the swing leg along -z (so a configuration of zeros is a straight vertical biped).
  Masses 3.2, 6.8, 20, 6.8, 3.2 kg; inertias about the COM 0.93, 1.08, 2.22, 1.08, 0.93 kg m^2 (the
  out-of-plane value iyy is the one that matters, ixx = izz are set equal and play no role in the plane);
  lengths 0.4, 0.4, 0.625, 0.4, 0.4 m; COM 0.272 m above the ankle, 0.237 m above the knee, 0.425 m above
  the hip, 0.163 m below the hip, 0.128 m below the swing knee.
  Torque limits: 100 N m on knees and hips, 0 on the passive stance ankle; joint rates 20 rad/s.
  Visuals (drawing only, no effect on the dynamics): cylinders along each leg segment, torso box, spheres
  at the stance contact point and the swing foot; stance leg red, swing leg blue, drawn 0.07 m to either
  side of the sagittal plane (y).
-->
<robot name="kelly5">
  <link name="ground">
    <visual name="stance_contact"><origin xyz="0 -0.07 0"/><geometry><sphere radius="0.02"/></geometry><material name="contact_dark"><color rgba="0.15 0.15 0.15 1"/></material></visual>
  </link>

  <joint name="stance_ankle" type="revolute">
    <parent link="ground"/><child link="stance_tibia"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="0" velocity="20"/>
  </joint>
  <link name="stance_tibia">
    <inertial><origin xyz="0 0 0.272"/><mass value="3.2"/>
      <inertia ixx="0.93" ixy="0" ixz="0" iyy="0.93" iyz="0" izz="0.93"/></inertial>
    <visual name="stance_tibia"><origin xyz="0 -0.07 0.2"/><geometry><cylinder radius="0.03" length="0.4"/></geometry><material name="stance_red"><color rgba="0.84 0.15 0.16 1"/></material></visual>
  </link>

  <joint name="stance_knee" type="revolute">
    <parent link="stance_tibia"/><child link="stance_femur"/>
    <origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="100" velocity="20"/>
  </joint>
  <link name="stance_femur">
    <inertial><origin xyz="0 0 0.237"/><mass value="6.8"/>
      <inertia ixx="1.08" ixy="0" ixz="0" iyy="1.08" iyz="0" izz="1.08"/></inertial>
    <visual name="stance_femur"><origin xyz="0 -0.07 0.2"/><geometry><cylinder radius="0.04" length="0.4"/></geometry><material name="stance_red"><color rgba="0.84 0.15 0.16 1"/></material></visual>
  </link>

  <joint name="stance_hip" type="revolute">
    <parent link="stance_femur"/><child link="torso"/>
    <origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="100" velocity="20"/>
  </joint>
  <link name="torso">
    <inertial><origin xyz="0 0 0.425"/><mass value="20"/>
      <inertia ixx="2.22" ixy="0" ixz="0" iyy="2.22" iyz="0" izz="2.22"/></inertial>
    <visual name="torso"><origin xyz="0 0 0.3125"/><geometry><box size="0.12 0.24 0.625"/></geometry><material name="torso_grey"><color rgba="0.62 0.64 0.68 1"/></material></visual>
  </link>
  <joint name="torso_top_fixed" type="fixed">
    <parent link="torso"/><child link="torso_top"/><origin xyz="0 0 0.625"/>
  </joint>
  <link name="torso_top"/>

  <joint name="swing_hip" type="revolute">
    <parent link="torso"/><child link="swing_femur"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="100" velocity="20"/>
  </joint>
  <link name="swing_femur">
    <inertial><origin xyz="0 0 -0.163"/><mass value="6.8"/>
      <inertia ixx="1.08" ixy="0" ixz="0" iyy="1.08" iyz="0" izz="1.08"/></inertial>
    <visual name="swing_femur"><origin xyz="0 0.07 -0.2"/><geometry><cylinder radius="0.04" length="0.4"/></geometry><material name="swing_blue"><color rgba="0.12 0.47 0.71 1"/></material></visual>
  </link>

  <joint name="swing_knee" type="revolute">
    <parent link="swing_femur"/><child link="swing_tibia"/>
    <origin xyz="0 0 -0.4"/><axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="100" velocity="20"/>
  </joint>
  <link name="swing_tibia">
    <inertial><origin xyz="0 0 -0.128"/><mass value="3.2"/>
      <inertia ixx="0.93" ixy="0" ixz="0" iyy="0.93" iyz="0" izz="0.93"/></inertial>
    <visual name="swing_tibia"><origin xyz="0 0.07 -0.2"/><geometry><cylinder radius="0.03" length="0.4"/></geometry><material name="swing_blue"><color rgba="0.12 0.47 0.71 1"/></material></visual>
  </link>
  <joint name="swing_foot_fixed" type="fixed">
    <parent link="swing_tibia"/><child link="swing_foot"/><origin xyz="0 0 -0.4"/>
  </joint>
  <link name="swing_foot">
    <visual name="swing_contact"><origin xyz="0 0.07 0"/><geometry><sphere radius="0.02"/></geometry><material name="contact_dark"><color rgba="0.15 0.15 0.15 1"/></material></visual>
  </link>

  <!-- Actuation: knees and hips (the stance ankle is passive). The swing foot is a unilateral point contact
       (sagittal plane, rows x, z): heel strike is its plastic impact (on kelly5_floating.urdf). -->
  <transmission name="stance_knee_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="stance_knee"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="stance_knee_actuator"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="stance_hip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="stance_hip"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="stance_hip_actuator"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="swing_hip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="swing_hip"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="swing_hip_actuator"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="swing_knee_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="swing_knee"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="swing_knee_actuator"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <contact name="swing_foot" link="swing_foot" type="point" plane="xz"/>
</robot>
