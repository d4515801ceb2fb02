"""Robot frame kinematics and forces at points: placements, Jacobians and J^T F against finite
differences and the power balance F . v_point = tau . v."""
import numpy as np

import p2us_pin as pp


def test_frame_jacobian_is_the_derivative_of_the_placement():
    robot = pp.load_robot("walker")
    rng = np.random.default_rng(0)
    q, v = rng.uniform(-0.5, 0.5, robot.nq), rng.uniform(-1, 1, robot.nv)
    J = robot.frame_jacobian(q, "toe_l")
    h = 1e-7
    p1 = robot.frame_placement(q + h * v, "toe_l")
    p0 = robot.frame_placement(q - h * v, "toe_l")
    np.testing.assert_allclose(J[:3] @ v, (p1.translation - p0.translation) / (2 * h), atol=1e-7)
    import pinocchio as pin
    w = pin.log3(p0.rotation.T @ p1.rotation) / (2 * h)          # body-frame rotation rate
    np.testing.assert_allclose(J[3:] @ v, robot.frame_placement(q, "toe_l").rotation @ w, atol=1e-6)


def test_point_force_does_the_work_of_the_force_on_the_moving_point():
    robot = pp.load_robot("walker")
    rng = np.random.default_rng(1)
    q, v = rng.uniform(-0.5, 0.5, robot.nq), rng.uniform(-1, 1, robot.nv)
    F = np.array([30.0, 0.0, -12.0])
    tau = robot.point_force(q, "hat", F)             # at the HAT's centre of mass
    com_local = robot.model.inertias[robot.model.getJointId("base_pitch")].lever

    def point(qq):
        M = robot.frame_placement(qq, "hat")
        return M.translation + M.rotation @ com_local

    h = 1e-7
    vp = (point(q + h * v) - point(q - h * v)) / (2 * h)
    assert abs(tau @ v - F @ vp) < 1e-6
    # a horizontal push on the HAT accelerates the base forward
    assert robot.point_force(q, "hat", [1.0, 0, 0])[0] == 1.0
