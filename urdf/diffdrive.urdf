<?xml version="1.0"?>
<!--
  Differential-drive wheeled mobile robot: a planar base (x, y, theta), two driven wheels on one axle and
  a passive ball caster.  Parameters of Kim, Seo & Cho 2009 (MRAFC), which are those of Fierro & Lewis
  1997: total mass m = 10 kg, total yaw inertia I = 5 kg m^2 about the vertical axis through the axle
  midpoint, wheel radius r = 0.05 m, L = 0.5 m read as the HALF axle (distance from the axle midpoint to
  each wheel; track width 2 L = 1 m): with a 1 m track a 10 kg body of I = 5 kg m^2 has a radius of
  gyration of 0.71 m, which a 0.5 m wide robot could not have (see docs/wheeled.md).

    body       mass kg   inertia kg m^2                          where
    base       9.6       izz 4.89975 (about the axle midpoint)   COM on the axle midpoint (d = 0)
    wheel x 2  0.2       spin (about y) 2.5e-4 = m r^2 / 2       centres at (0, -/+ 0.5, 0) of the base
                         diametral 1.25e-4 = m r^2 / 4 (thin disc)
    total      10.0      yaw: 4.89975 + 2 (0.2 * 0.5^2 + 1.25e-4) = 5.0 about the axle midpoint

  Base frame: origin at the axle midpoint, x forward, y to the left, z up, at the wheel-centre height
  r above the ground (the planar joint's origin).  The root joint is a URDF `planar` joint (Pinocchio
  JointModelPlanar: q = [x, y, cos theta, sin theta], v = [vx, vy, omega] in the base frame).  Wheel
  joints are revolute about +y (a positive rate drives the robot forward); the right wheel comes first
  (u = [phi_dot_R, phi_dot_L]).  Wheel-torque limit 2 N m (the joints' effort limit, ASSUMPTION; the
  papers give none).  The caster is a ball caster fixed under the rear of the base: it carries no load in
  this planar model and adds no constraint (frictionless).  <rolling> marks both driven wheels as rolling
  without slip on the ground (docs/urdf_extensions.md).
-->
<robot name="diffdrive">
  <link name="world"/>
  <joint name="base" type="planar">
    <parent link="world"/><child link="base_link"/><origin xyz="0 0 0.05"/><axis xyz="0 0 1"/>
  </joint>
  <link name="base_link">
    <inertial><origin xyz="0 0 0"/><mass value="9.6"/>
      <inertia ixx="2.5" ixy="0" ixz="0" iyy="2.5" iyz="0" izz="4.89975"/></inertial>
    <visual name="chassis"><origin xyz="-0.15 0 0.08"/><geometry><box size="0.7 0.84 0.12"/></geometry>
      <material name="chassis_blue"><color rgba="0.25 0.45 0.75 1"/></material></visual>
    <visual name="heading"><origin xyz="0.16 0 0.145"/><geometry><box size="0.12 0.06 0.01"/></geometry>
      <material name="heading_white"><color rgba="0.95 0.95 0.95 1"/></material></visual>
  </link>
  <joint name="caster_mount" type="fixed">
    <parent link="base_link"/><child link="caster"/><origin xyz="-0.4 0 -0.025"/>
  </joint>
  <link name="caster">
    <visual name="caster_ball"><geometry><sphere radius="0.025"/></geometry>
      <material name="caster_grey"><color rgba="0.5 0.5 0.5 1"/></material></visual>
  </link>

  <joint name="wheel_right" type="revolute">
    <parent link="base_link"/><child link="wheel_right_link"/><origin xyz="0 -0.5 0"/><axis xyz="0 1 0"/>
    <limit lower="-1e6" upper="1e6" effort="2.0" velocity="100"/>
  </joint>
  <link name="wheel_right_link">
    <inertial><mass value="0.2"/><inertia ixx="1.25e-4" ixy="0" ixz="0" iyy="2.5e-4" iyz="0" izz="1.25e-4"/></inertial>
    <visual name="tyre_right"><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.03"/></geometry>
      <material name="tyre_black"><color rgba="0.12 0.12 0.12 1"/></material></visual>
    <visual name="spoke_right"><origin xyz="0 -0.017 0"/><geometry><box size="0.08 0.004 0.012"/></geometry>
      <material name="spoke_yellow"><color rgba="0.95 0.8 0.2 1"/></material></visual>
  </link>
  <joint name="wheel_left" type="revolute">
    <parent link="base_link"/><child link="wheel_left_link"/><origin xyz="0 0.5 0"/><axis xyz="0 1 0"/>
    <limit lower="-1e6" upper="1e6" effort="2.0" velocity="100"/>
  </joint>
  <link name="wheel_left_link">
    <inertial><mass value="0.2"/><inertia ixx="1.25e-4" ixy="0" ixz="0" iyy="2.5e-4" iyz="0" izz="1.25e-4"/></inertial>
    <visual name="tyre_left"><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.03"/></geometry>
      <material name="tyre_black"><color rgba="0.12 0.12 0.12 1"/></material></visual>
    <visual name="spoke_left"><origin xyz="0 0.017 0"/><geometry><box size="0.08 0.004 0.012"/></geometry>
      <material name="spoke_yellow"><color rgba="0.95 0.8 0.2 1"/></material></visual>
  </link>

  <rolling name="roll_right" wheel="wheel_right" radius="0.05"/>
  <rolling name="roll_left" wheel="wheel_left" radius="0.05"/>

  <transmission name="wheel_right_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wheel_right"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="wheel_right_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="wheel_left_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wheel_left"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="wheel_left_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <task_frame link="base_link" type="position"/>
</robot>
