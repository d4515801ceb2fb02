"""Models, relabel maps and the plastic impact map."""
import numpy as np
import pinocchio as pin

from p2us_pin.families.walker.model import (PinDynamics, kelly5_floating_model, kelly5_model, kelly5_relabel,
                                   walker_model, walker_relabel)


def test_kelly5_parameters_from_sheet():
    m = kelly5_model()
    assert m.nq == 5
    masses = [m.inertias[i].mass for i in range(1, 6)]
    np.testing.assert_allclose(masses, [3.2, 6.8, 20, 6.8, 3.2])
    np.testing.assert_allclose([m.inertias[i].inertia[1, 1] for i in range(1, 6)], [0.93, 1.08, 2.22, 1.08, 0.93])
    np.testing.assert_allclose([m.inertias[i].lever[2] for i in range(1, 6)], [0.272, 0.237, 0.425, -0.163, -0.128])
    dyn = PinDynamics(m)
    dyn.kinematics(np.zeros(5))
    np.testing.assert_allclose(dyn.frame_pos("torso_top"), [0, 0.8 + 0.625])
    np.testing.assert_allclose(dyn.frame_pos("swing_foot"), [0, 0], atol=1e-15)
    np.testing.assert_allclose(m.effortLimit, [0, 100, 100, 100, 100])


def test_walker_winter_parameters():
    m = walker_model()
    assert m.nq == 9 and abs(pin.computeTotalMass(m) - 70.0) < 1e-9
    dyn = PinDynamics(m)
    dyn.kinematics(np.zeros(9))
    # standing straight: sole 0.4287 + 0.4305 + 0.06825 below the hip, foot 0.21 long between heel and toe
    np.testing.assert_allclose(dyn.frame_pos("heel_r"), [-0.05, -(0.4287 + 0.4305 + 0.06825)])
    np.testing.assert_allclose(dyn.frame_pos("toe_l") - dyn.frame_pos("heel_l"), [0.21, 0.0], atol=1e-12)


def test_kelly5_relabel_swaps_the_legs_geometrically():
    rng = np.random.default_rng(0)
    dyn = PinDynamics(kelly5_model())
    R = kelly5_relabel()
    for _ in range(5):
        q = rng.uniform(-0.8, 0.8, 5)
        dyn.kinematics(q)
        p_sw = dyn.frame_pos("swing_foot")
        hip = dyn.data.oMi[3].translation[[0, 2]]
        top = dyn.frame_pos("torso_top")
        knee_sw = dyn.data.oMi[5].translation[[0, 2]]
        dyn.kinematics(R @ q)  # new chain rooted at the old swing foot
        np.testing.assert_allclose(dyn.frame_pos("swing_foot") + p_sw, [0, 0], atol=1e-12)
        np.testing.assert_allclose(dyn.data.oMi[3].translation[[0, 2]] + p_sw, hip, atol=1e-12)
        np.testing.assert_allclose(dyn.frame_pos("torso_top") + p_sw, top, atol=1e-12)
        np.testing.assert_allclose(dyn.data.oMi[2].translation[[0, 2]] + p_sw, knee_sw, atol=1e-12)
    np.testing.assert_allclose(R @ R, np.eye(5), atol=1e-12)


def test_walker_relabel_swaps_feet():
    m = walker_model()
    dyn = PinDynamics(m)
    P = walker_relabel(m)
    q = np.random.default_rng(2).uniform(-0.5, 0.5, 9)
    dyn.kinematics(q)
    a = {f: dyn.frame_pos(f) for f in ("heel_r", "toe_r", "heel_l", "toe_l")}
    dyn.kinematics(P @ q)
    for f, g in (("heel_r", "heel_l"), ("toe_r", "toe_l"), ("heel_l", "heel_r")):
        np.testing.assert_allclose(dyn.frame_pos(f), a[g], atol=1e-12)
    np.testing.assert_allclose(P @ P, np.eye(9))


def _angular_momentum_about(model, data, q, v, p):
    pin.computeCentroidalMomentum(model, data, q, v)
    c = data.com[0]
    hg = data.hg
    mtot = pin.computeTotalMass(model)
    return hg.angular[1] + np.cross(c - p, hg.linear)[1]


def test_kelly5_impact_conserves_angular_momentum_about_impact_point():
    model = kelly5_floating_model()
    data = model.createData()
    dyn = PinDynamics(model)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = np.concatenate([[0, 0], rng.uniform(-0.6, 0.6, 5)])
        v = np.concatenate([[0, 0], rng.uniform(-3, 3, 5)])
        dyn.kinematics(q)
        p = dyn.data.oMf[model.getFrameId("swing_foot")].translation.copy()
        L0 = _angular_momentum_about(model, data, q, v, p)
        vp, imp = dyn.impact(q, v, ["swing_foot"])
        L1 = _angular_momentum_about(model, data, q, vp, p)
        assert abs(L1 - L0) < 1e-10 * max(1.0, abs(L0))
        J, _ = dyn.contact_jac(q, vp, ["swing_foot"])
        np.testing.assert_allclose(J @ vp, 0, atol=1e-12)
        # the impact changes the velocity (not a trivial identity map) and dissipates energy
        assert np.linalg.norm(vp - v) > 1e-3
        M = dyn.mass(q)
        assert vp @ M @ vp <= v @ M @ v + 1e-12


def test_walker_impact_zeroes_contact_velocities_and_matches_pinocchio():
    model = walker_model()
    dyn = PinDynamics(model)
    rng = np.random.default_rng(4)
    q = rng.uniform(-0.4, 0.4, 9)
    v = rng.uniform(-1, 1, 9)
    rows = [("heel_l", ("x", "z")), ("toe_l", ("z",)), ("toe_r", ("x", "z"))]
    vp, imp = dyn.impact(q, v, rows)
    J, _ = dyn.contact_jac(q, vp, rows)
    np.testing.assert_allclose(J @ vp, 0, atol=1e-12)
    # generalized momentum jump equals J^T impulse
    np.testing.assert_allclose(dyn.mass(q) @ (vp - v), J.T @ imp, atol=1e-10)
    # and Pinocchio's own impulse dynamics (same KKT system) agrees
    data = model.createData()
    vp2 = pin.impulseDynamics(model, data, q, v, J, 0.0, 0.0)
    np.testing.assert_allclose(vp2, vp, atol=1e-9)


def test_constrained_forward_dynamics_matches_pinocchio_constraint_dynamics():
    model = walker_model()
    data = model.createData()
    dyn = PinDynamics(model)
    rng = np.random.default_rng(5)
    q = rng.uniform(-0.4, 0.4, 9)
    v = rng.uniform(-1, 1, 9)
    tau = rng.uniform(-20, 20, 9)
    a, lam = dyn.forward(q, v, tau, [("toe_r", ("x", "z")), ("heel_l", ("x", "z"))])
    # reference: pin 3D point contacts at the two frames (y rows are identically zero in the plane)
    cms = []
    for fr in ("toe_r", "heel_l"):
        f = model.frames[model.getFrameId(fr)]
        cms.append(pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, model, f.parentJoint, f.placement,
                                            0, pin.SE3(np.eye(3), np.zeros(3)), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED))
    cds = [c.createData() for c in cms]
    pin.initConstraintDynamics(model, data, cms, cds)
    prox = pin.ProximalSettings(1e-12, 1e-10, 50)
    a_ref = pin.constraintDynamics(model, data, q, v, tau, cms, cds, prox)
    np.testing.assert_allclose(a, a_ref, atol=1e-7)
