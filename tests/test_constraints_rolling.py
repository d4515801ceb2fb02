"""Rolling without slip (velocity-only constraint): a unicycle on a planar base.

A wheel (radius R, spin axis y of the base) on a Pinocchio planar base joint. With the wheel rate
phi' and the yaw rate w constant (no torque: both are conserved here), the contact point draws the
circle of radius R phi' / w; the rolling rows hold to round-off with no position residual, and the
projection leaves the (unconstrained) position alone.
"""

from __future__ import annotations

import numpy as np

import p2us_pin as pp

R = 0.05

URDF = f"""<robot name="unicycle">
  <link name="world"/>
  <link name="base"><inertial><origin xyz="0 0 {R}"/><mass value="2.0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="planar" type="planar"><parent link="world"/><child link="base"/><origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-100" upper="100" effort="0" velocity="100"/></joint>
  <link name="wheel"><inertial><mass value="0.5"/>
    <inertia ixx="0.0004" iyy="0.0006" izz="0.0004" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="spin" type="revolute"><parent link="base"/><child link="wheel"/><origin xyz="0 0 {R}"/>
    <axis xyz="0 1 0"/><limit lower="-1e4" upper="1e4" effort="5" velocity="100"/></joint>
  <rolling name="roll" wheel="spin" radius="{R}"/>
  <transmission name="t"><type>transmission_interface/SimpleTransmission</type><joint name="spin"/></transmission>
</robot>"""


def test_unicycle_rolls_on_its_circle(tmp_path):
    p = tmp_path / "unicycle.urdf"
    p.write_text(URDF)
    robot = pp.load_robot(p)
    assert robot.nh == 0 and robot.nc == 2 and not robot.native
    assert robot.ni == 2 and 3 in robot.idx_vi  # the wheel rate is independent (velocity index 3)
    q0 = robot.q_neutral.copy()
    phid, w = 8.0, 0.5  # rad/s: forward speed R phid = 0.4 m/s, circle radius 0.8 m
    u = np.zeros(robot.ni)
    u[list(robot.idx_vi).index(3)] = phid
    u[[i for i, j in enumerate(robot.idx_vi) if j != 3][0]] = w if 2 in robot.idx_vi else 0.0
    v0 = robot.velocity_from_independent(q0, u)
    if 2 not in robot.idx_vi:  # the yaw rate is dependent: set it through the constraint-consistent basis
        v0 = robot.project(q0, np.array([R * phid, 0.0, w, phid]))[1]
    np.testing.assert_allclose(v0, [R * phid, 0.0, w, phid], atol=1e-12)
    log = pp.simulate(robot, None, duration=2.0, dt=1e-3, q0=q0, v0=v0, check_limits=False)
    # base position on the circle of radius R phid / w centred at (0, R phid / w)
    rad = R * phid / w
    t = log.t
    x_ref, y_ref = rad * np.sin(w * t), rad * (1 - np.cos(w * t))
    assert np.abs(log.q[:, 0] - x_ref).max() < 1e-9 and np.abs(log.q[:, 1] - y_ref).max() < 1e-9
    # the rolling rows hold at every logged state
    worst = max(np.abs(robot.constraint_jacobian(q) @ v).max() for q, v in zip(log.q[::100], log.v[::100]))
    assert worst < 1e-12
    assert np.abs(log.energy - log.energy[0]).max() < 1e-10
