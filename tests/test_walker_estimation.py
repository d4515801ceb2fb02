"""What the walker's controller measures: the estimator (noise statistics, seeding, delay, leg-kinematics
base) and the controller's kinematic contact detection."""
import numpy as np
import pytest

from p2us_pin.families.walker.estimation import Sensing, StateEstimator
from p2us_pin.families.walker.models import FEET, POINTS, joint_index, plane_position, walker_robot
from p2us_pin.controllers.walker_qp import WalkerQP


def _standing(robot):
    q = np.zeros(9)
    for n, val in (("knee_r", 0.3), ("knee_l", 0.3), ("hip_r", -0.15), ("hip_l", -0.15), ("ankle_r", -0.15),
                   ("ankle_l", -0.15)):
        q[joint_index(robot, n)] = val
    q[1] = -plane_position(robot, q, "heel_r")[1]
    return q


def test_ideal_sensing_is_the_plant_state():
    robot = walker_robot()
    est = StateEstimator(robot, Sensing(), 1e-3)
    rng = np.random.default_rng(0)
    q, v = rng.uniform(-0.3, 0.3, 9), rng.uniform(-1, 1, 9)
    for _ in range(3):
        qn = q + 1e-3 * v              # the plant's position update q+ = q + dt v+
        qh, vh = est.measure(qn, v)
        np.testing.assert_array_equal(qh, qn)
        np.testing.assert_allclose(vh, v, atol=1e-10)   # differences of exact readings are the rates
        q = qn


def test_noise_is_seeded_with_the_stated_deviation_and_the_delay_is_one_tick():
    robot = walker_robot()
    q, v = _standing(robot), np.zeros(9)
    s = Sensing(encoder_rad=2e-4, imu_pitch_rad=3e-3, gyro_rad_s=0.01, delay_ticks=1, seed=7)
    a, b = StateEstimator(robot, s, 1e-3), StateEstimator(robot, s, 1e-3)
    out_a = [a.measure(q, v) for _ in range(2000)]
    out_b = [b.measure(q, v) for _ in range(2000)]
    np.testing.assert_array_equal(out_a[-1][0], out_b[-1][0])            # same seed, same readings
    enc = np.array([o[0][3:] for o in out_a[1:]]) - q[3:]
    assert np.std(enc) == pytest.approx(2e-4, rel=0.05)
    assert np.std([o[0][2] for o in out_a[1:]]) == pytest.approx(3e-3, rel=0.1)
    assert np.std([o[1][2] for o in out_a[1:]]) == pytest.approx(0.01, rel=0.1)
    # one-tick delay: what the controller gets at tick k is the estimate made at tick k - 1
    c = StateEstimator(robot, Sensing(delay_ticks=1), 1e-3)
    first = c.measure(q, v)[0].copy()
    q2 = q.copy(); q2[4] += 0.01
    np.testing.assert_array_equal(c.measure(q2, v)[0], first)
    np.testing.assert_array_equal(c.measure(q2, v)[0], q2)


def test_leg_kinematics_base_finds_the_standing_height_and_zero_velocity():
    robot = walker_robot()
    q = _standing(robot)
    est = StateEstimator(robot, Sensing(base="kinematic"), 1e-3)
    qh, vh = est.measure(q, np.zeros(9))
    assert qh[1] == pytest.approx(q[1], abs=1e-12) and np.allclose(vh, 0)
    # a rate on the stance knee moves the base the way the foot, held on the ground, pushes it
    v = np.zeros(9); v[joint_index(robot, "knee_r")] = 0.5; v[joint_index(robot, "knee_l")] = 0.5
    qh, vh = est.measure(q, v)
    Jh = robot.frame_jacobian(qh, "heel_r")[[0, 2]]
    np.testing.assert_allclose(Jh @ vh, 0, atol=1e-9)


def test_controller_detects_contacts_from_its_own_kinematics():
    robot = walker_robot()
    q = _standing(robot)
    ctrl = WalkerQP({}, 6, bodies=FEET)
    assert set(ctrl.detect(robot.full_terms(q, np.zeros(9), POINTS), np.zeros(9))) == set(POINTS)
    q_up = q.copy(); q_up[1] += 0.01                 # 1 cm above the ground: nothing touches
    assert ctrl.detect(robot.full_terms(q_up, np.zeros(9), POINTS), np.zeros(9)) == ()
    v = np.zeros(9); v[0] = 0.5                      # on the ground but sliding at 0.5 m/s: not a contact
    assert ctrl.detect(robot.full_terms(q, v, POINTS), v) == ()
