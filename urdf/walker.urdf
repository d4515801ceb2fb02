<?xml version="1.0"?>
<!--
  Planar seven-segment biped (HAT, 2 thighs, 2 shanks, 2 feet), sagittal plane x (forward) / z (up),
  every revolute joint about +y.  Body: 70 kg, 1.75 m.  Segment data from Winter's anthropometric table
  (D. A. Winter, Biomechanics and Motor Control of Human Movement; segment lengths as fractions of height
  after Drillis & Contini, mass fractions of body mass, COM from the proximal joint, radius of gyration
  about the COM as fractions of segment length):

    segment  mass frac  mass kg  length frac  length m  COM frac (prox)  COM m   rgyr frac  Iyy kg m^2
    HAT      0.678      47.46    0.288        0.504     0.626            0.3155  0.496      2.96587
    thigh    0.100       7.000   0.245        0.4287    0.433            0.1856  0.323      0.13425
    shank    0.0465      3.255   0.246        0.4305    0.433            0.1864  0.302      0.05502
    foot     0.0145      1.015   0.152 (len)  0.266     0.50 (ankle-MT)  -       0.475      0.01620
    ankle height above the sole 0.039 H = 0.06825 m.          total mass 47.46 + 2 (7 + 3.255 + 1.015) = 70.0 kg

  HAT length is greater trochanter (0.530 H) to shoulder (0.818 H).  Foot: COM half way between the ankle
  and the ball of the foot, 0.08 m forward and 0.035 m below the ankle; contact points heel 0.05 m behind
  and toe (ball, metatarsal heads) 0.16 m ahead of the ankle, both on the sole (the foot's full 0.266 m
  length is ankle-heel 0.05 + ankle-tip 0.216; the toe tip beyond the ball is not modelled).
  Out-of-plane inertias ixx (= iyy) and izz are placeholders: only iyy acts in the plane.

  Planar floating base: URDF has no planar joint, so the HAT is carried by a chain of URDF joints
  world -> base_x (prismatic along x) -> base_z (prismatic along z) -> base_pitch (revolute about y) -> hat,
  through two massless intermediate links.  q = [x, z, pitch, then hip, knee, ankle of each leg in the order
  Pinocchio builds them (pin 4.1: left leg first); code looks joints up by name;
  the HAT origin is the hip joint centre.  Angles are relative; knee flexion is positive (lower limit 0 =
  no hyperextension).  Torque limits 200 N m on hips, knees and ankles (effort), velocity limits in rad/s.
  Visuals (drawing only, no effect on the dynamics): HAT box + head sphere, thigh and shank cylinders,
  foot box (heel to toe tip, sole at the contact height), small spheres at the heel / toe contact points;
  right leg red, left leg blue, drawn 0.09 m to either side of the sagittal plane (y) so both legs show.
-->
<robot name="walker">
  <link name="world"/>
  <joint name="base_x" type="prismatic">
    <parent link="world"/><child link="base_x_link"/><origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="0" velocity="10"/>
  </joint>
  <link name="base_x_link"/>
  <joint name="base_z" type="prismatic">
    <parent link="base_x_link"/><child link="base_z_link"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-10" upper="10" effort="0" velocity="10"/>
  </joint>
  <link name="base_z_link"/>
  <joint name="base_pitch" type="revolute">
    <parent link="base_z_link"/><child link="hat"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="0" velocity="10"/>
  </joint>
  <link name="hat">
    <inertial><origin xyz="0 0 0.3155"/><mass value="47.46"/>
      <inertia ixx="2.96587" ixy="0" ixz="0" iyy="2.96587" iyz="0" izz="0.5"/></inertial>
    <visual name="hat_trunk"><origin xyz="0 0 0.252"/><geometry><box size="0.16 0.30 0.504"/></geometry><material name="hat_grey"><color rgba="0.62 0.64 0.68 1"/></material></visual>
    <visual name="hat_head"><origin xyz="0 0 0.624"/><geometry><sphere radius="0.10"/></geometry><material name="hat_grey"><color rgba="0.62 0.64 0.68 1"/></material></visual>
  </link>

  <joint name="hip_r" type="revolute">
    <parent link="hat"/><child link="thigh_r"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.8" effort="200" velocity="12"/>
  </joint>
  <link name="thigh_r">
    <inertial><origin xyz="0 0 -0.1856"/><mass value="7.0"/>
      <inertia ixx="0.13425" ixy="0" ixz="0" iyy="0.13425" iyz="0" izz="0.02"/></inertial>
    <visual name="thigh_r"><origin xyz="0 -0.09 -0.21435"/><geometry><cylinder radius="0.055" length="0.4287"/></geometry><material name="right_red"><color rgba="0.84 0.15 0.16 1"/></material></visual>
  </link>
  <joint name="knee_r" type="revolute">
    <parent link="thigh_r"/><child link="shank_r"/><origin xyz="0 0 -0.4287"/><axis xyz="0 1 0"/>
    <limit lower="0.0" upper="2.4" effort="200" velocity="15"/>
  </joint>
  <link name="shank_r">
    <inertial><origin xyz="0 0 -0.1864"/><mass value="3.255"/>
      <inertia ixx="0.05502" ixy="0" ixz="0" iyy="0.05502" iyz="0" izz="0.006"/></inertial>
    <visual name="shank_r"><origin xyz="0 -0.09 -0.21525"/><geometry><cylinder radius="0.04" length="0.4305"/></geometry><material name="right_red"><color rgba="0.84 0.15 0.16 1"/></material></visual>
  </link>
  <joint name="ankle_r" type="revolute">
    <parent link="shank_r"/><child link="foot_r"/><origin xyz="0 0 -0.4305"/><axis xyz="0 1 0"/>
    <limit lower="-0.8" upper="0.8" effort="200" velocity="15"/>
  </joint>
  <link name="foot_r">
    <inertial><origin xyz="0.08 0 -0.035"/><mass value="1.015"/>
      <inertia ixx="0.0162" ixy="0" ixz="0" iyy="0.0162" iyz="0" izz="0.0162"/></inertial>
    <visual name="foot_r"><origin xyz="0.083 -0.09 -0.044125"/><geometry><box size="0.266 0.09 0.04825"/></geometry><material name="right_red"><color rgba="0.84 0.15 0.16 1"/></material></visual>
  </link>
  <joint name="heel_r_fixed" type="fixed">
    <parent link="foot_r"/><child link="heel_r"/><origin xyz="-0.05 0 -0.06825"/>
  </joint>
  <link name="heel_r">
    <visual name="heel_r"><origin xyz="0 -0.09 0"/><geometry><sphere radius="0.015"/></geometry><material name="contact_dark"><color rgba="0.15 0.15 0.15 1"/></material></visual>
  </link>
  <joint name="toe_r_fixed" type="fixed">
    <parent link="foot_r"/><child link="toe_r"/><origin xyz="0.16 0 -0.06825"/>
  </joint>
  <link name="toe_r">
    <visual name="toe_r"><origin xyz="0 -0.09 0"/><geometry><sphere radius="0.015"/></geometry><material name="contact_dark"><color rgba="0.15 0.15 0.15 1"/></material></visual>
  </link>

  <joint name="hip_l" type="revolute">
    <parent link="hat"/><child link="thigh_l"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.8" effort="200" velocity="12"/>
  </joint>
  <link name="thigh_l">
    <inertial><origin xyz="0 0 -0.1856"/><mass value="7.0"/>
      <inertia ixx="0.13425" ixy="0" ixz="0" iyy="0.13425" iyz="0" izz="0.02"/></inertial>
    <visual name="thigh_l"><origin xyz="0 0.09 -0.21435"/><geometry><cylinder radius="0.055" length="0.4287"/></geometry><material name="left_blue"><color rgba="0.12 0.47 0.71 1"/></material></visual>
  </link>
  <joint name="knee_l" type="revolute">
    <parent link="thigh_l"/><child link="shank_l"/><origin xyz="0 0 -0.4287"/><axis xyz="0 1 0"/>
    <limit lower="0.0" upper="2.4" effort="200" velocity="15"/>
  </joint>
  <link name="shank_l">
    <inertial><origin xyz="0 0 -0.1864"/><mass value="3.255"/>
      <inertia ixx="0.05502" ixy="0" ixz="0" iyy="0.05502" iyz="0" izz="0.006"/></inertial>
    <visual name="shank_l"><origin xyz="0 0.09 -0.21525"/><geometry><cylinder radius="0.04" length="0.4305"/></geometry><material name="left_blue"><color rgba="0.12 0.47 0.71 1"/></material></visual>
  </link>
  <joint name="ankle_l" type="revolute">
    <parent link="shank_l"/><child link="foot_l"/><origin xyz="0 0 -0.4305"/><axis xyz="0 1 0"/>
    <limit lower="-0.8" upper="0.8" effort="200" velocity="15"/>
  </joint>
  <link name="foot_l">
    <inertial><origin xyz="0.08 0 -0.035"/><mass value="1.015"/>
      <inertia ixx="0.0162" ixy="0" ixz="0" iyy="0.0162" iyz="0" izz="0.0162"/></inertial>
    <visual name="foot_l"><origin xyz="0.083 0.09 -0.044125"/><geometry><box size="0.266 0.09 0.04825"/></geometry><material name="left_blue"><color rgba="0.12 0.47 0.71 1"/></material></visual>
  </link>
  <joint name="heel_l_fixed" type="fixed">
    <parent link="foot_l"/><child link="heel_l"/><origin xyz="-0.05 0 -0.06825"/>
  </joint>
  <link name="heel_l">
    <visual name="heel_l"><origin xyz="0 0.09 0"/><geometry><sphere radius="0.015"/></geometry><material name="contact_dark"><color rgba="0.15 0.15 0.15 1"/></material></visual>
  </link>
  <joint name="toe_l_fixed" type="fixed">
    <parent link="foot_l"/><child link="toe_l"/><origin xyz="0.16 0 -0.06825"/>
  </joint>
  <link name="toe_l">
    <visual name="toe_l"><origin xyz="0 0.09 0"/><geometry><sphere radius="0.015"/></geometry><material name="contact_dark"><color rgba="0.15 0.15 0.15 1"/></material></visual>
  </link>

  <!-- Actuation: the six leg joints (the planar base x, z, pitch is unactuated: an under-actuated floating
       base). Contacts: heel and toe of each foot are unilateral point contacts with the ground z = 0 in the
       sagittal plane (rows x, z); the friction coefficient is set by the scenario (walk.mu). -->
  <transmission name="hip_r_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="hip_r"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="hip_r_actuator"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="knee_r_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="knee_r"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="knee_r_actuator"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="ankle_r_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="ankle_r"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="ankle_r_actuator"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="hip_l_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="hip_l"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="hip_l_actuator"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="knee_l_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="knee_l"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="knee_l_actuator"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="ankle_l_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="ankle_l"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="ankle_l_actuator"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <contact name="heel_r" link="heel_r" type="point" plane="xz"/>
  <contact name="toe_r" link="toe_r" type="point" plane="xz"/>
  <contact name="heel_l" link="heel_l" type="point" plane="xz"/>
  <contact name="toe_l" link="toe_l" type="point" plane="xz"/>
</robot>
