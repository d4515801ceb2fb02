"""Order of accuracy of the simulator on a free-flying body (a Lie-group configuration space).

A torque-free asymmetric rigid body (no gravity) conserves its kinetic energy and its angular
momentum in the world frame, L = R I w. With the Munthe-Kaas form of RK4 the error in L after a
fixed time shrinks like dt^4 (a naive RK4 that adds body velocities of different stages as if they
lived in one tangent space is only 2nd order in the orientation).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import p2us_pin as pp

URDF = """<robot name="spinner"><link name="world"/>
<joint name="free" type="floating"><parent link="world"/><child link="body"/></joint>
<link name="body"><inertial><origin xyz="0 0 0"/><mass value="1.0"/>
<inertia ixx="1.0" ixy="0" ixz="0" iyy="2.0" iyz="0" izz="3.0"/></inertial></link>
</robot>"""


def _momentum_error(robot, dt, duration=5.0):
    q0 = pin.neutral(robot.model)
    v0 = np.array([0.0, 0.0, 0.0, 1.0, 0.05, 3.0])  # near the unstable middle axis: a hard case
    log = pp.simulate(robot, None, duration=duration, dt=dt, q0=q0, v0=v0)
    inertia = np.diag([1.0, 2.0, 3.0])
    L = np.array([pin.XYZQUATToSE3(q).rotation @ inertia @ v[3:] for q, v in zip(log.q, log.v)])
    return np.abs(L - L[0]).max(), np.abs(log.kinetic - log.kinetic[0]).max() / log.kinetic[0]


def test_rk4_is_fourth_order_on_a_free_body(tmp_path):
    p = tmp_path / "spinner.urdf"
    p.write_text(URDF)
    robot = pp.load_robot(p)
    robot.model.gravity.linear[:] = 0.0
    e1, k1 = _momentum_error(robot, 4e-3)
    e2, k2 = _momentum_error(robot, 2e-3)
    order = np.log2(e1 / e2)
    assert order > 3.5, f"angular-momentum error order {order:.2f} (errors {e1:.3g}, {e2:.3g})"
    assert e2 < 1e-9
    assert k2 < 1e-11


def test_semi_implicit_run_leaves_the_robot_without_baumgarte():
    """The Baumgarte gains of a semi-implicit run must not leak into later dynamics calls."""
    robot = pp.load_robot("p2us")
    q = robot.assemble([0.07, 0.09, 0.08])
    q_off = pin.integrate(robot.model, q, 1e-4 * np.ones(robot.nv))  # slightly off the loops
    v = np.zeros(robot.nv)
    before = robot.forward_dynamics(q_off, v, np.zeros(3)).copy()
    pp.simulate(robot, None, duration=0.02, dt=1e-3, q0=q, integrator="semi_implicit", baumgarte=(400.0, 40.0))
    after = robot.forward_dynamics(q_off, v, np.zeros(3))
    np.testing.assert_allclose(after, before, rtol=1e-12, atol=1e-12)
