"""QP controller and contact plant in isolation."""
import numpy as np

from p2us_pin.families.walker.contact_sim import WalkerPlant
from p2us_pin.families.walker.gait import ACTUATED, actuation_matrix
from p2us_pin.families.walker.model import PinDynamics, joint_index, walker_model
from p2us_pin.controllers.walker_qp import WalkerQP


def _standing():
    model = walker_model()
    q = np.zeros(9)
    q[joint_index(model, "knee_r")] = q[joint_index(model, "knee_l")] = 0.3
    q[joint_index(model, "hip_r")] = q[joint_index(model, "hip_l")] = -0.15
    q[joint_index(model, "ankle_r")] = q[joint_index(model, "ankle_l")] = -0.15
    dyn = PinDynamics(model)
    dyn.kinematics(q)
    q[1] = -dyn.frame_pos("heel_r")[1]
    return model, dyn, q


def _ctrl_inputs(dyn, q, v, pts):
    M, h = dyn.mass(q), dyn.nle(q, v)
    dyn.kinematics(q, v)
    Jc = np.vstack([dyn.frame_jac(p) for p in pts])
    Jh = np.vstack([dyn.frame_jac("heel_r"), dyn.frame_jac("toe_r", ("z",)),
                    dyn.frame_jac("heel_l"), dyn.frame_jac("toe_l", ("z",))])
    dJ = np.concatenate([dyn.frame_dJv("heel_r"), dyn.frame_dJv("toe_r", ("z",)),
                         dyn.frame_dJv("heel_l"), dyn.frame_dJv("toe_l", ("z",))])
    return M, h, Jc, Jh, dJ


def test_qp_solution_satisfies_dynamics_contacts_and_cone():
    model, dyn, q = _standing()
    v = np.zeros(9)
    pts = ["heel_r", "toe_r", "heel_l", "toe_l"]
    M, h, Jc, Jh, dJ = _ctrl_inputs(dyn, q, v, pts)
    act = [joint_index(model, n) for n in ACTUATED]
    ctrl = WalkerQP(9, act, np.full(6, 200.0), mu=0.5, w_task=np.r_[0, 0, np.ones(7)])
    a_des = np.zeros(9); a_des[2] = 1.0   # ask for a HAT pitch acceleration
    tau, a, f = ctrl.solve(M, h, Jc, Jh, dJ, v, a_des)
    B = actuation_matrix(model)
    np.testing.assert_allclose(M @ a + h, B @ tau + Jc.T @ f, atol=1e-5)
    np.testing.assert_allclose(Jh @ a + dJ, 0, atol=1e-5)
    F = f.reshape(-1, 2)
    assert np.all(F[:, 1] >= -1e-6) and np.all(np.abs(F[:, 0]) <= 0.5 * F[:, 1] + 1e-5)
    assert abs(F[:, 1].sum() - 70 * 9.81) < 70 * 9.81 * 0.2
    assert a[2] > 0.1       # the pitch task is served
    # warm-started second tick gives the same answer
    tau2, a2, f2 = ctrl.solve(M, h, Jc, Jh, dJ, v, a_des)
    np.testing.assert_allclose(tau2, tau, atol=1e-4)


def test_plant_standing_under_qp_control_is_static():
    model, dyn, q = _standing()
    v = np.zeros(9)
    plant = WalkerPlant(PinDynamics(model), mu=0.6)
    act = [joint_index(model, n) for n in ACTUATED]
    ctrl = WalkerQP(9, act, np.full(6, 200.0), mu=0.5, w_task=np.r_[0, 0, np.ones(7)])
    B = actuation_matrix(model)
    q0 = q.copy()
    pts = ["heel_r", "toe_r", "heel_l", "toe_l"]
    dyn.kinematics(q)
    feet0 = np.array([dyn.frame_pos(p) for p in pts])
    for _ in range(500):
        M, h, Jc, Jh, dJ = _ctrl_inputs(dyn, q, v, pts)
        a_des = 100 * (q0 - q) - 20 * v
        tau, _, _ = ctrl.solve(M, h, Jc, Jh, dJ, v, a_des)
        q, v = plant.step(q, v, B @ tau)
    f = plant.last["forces"]
    assert abs(sum(x[1] for x in f.values()) - 70 * 9.81) < 1.0
    assert np.abs(q - q0).max() < 5e-3 and np.abs(v).max() < 1e-2     # holds the posture
    dyn.kinematics(q)
    feet = np.array([dyn.frame_pos(p) for p in pts])
    assert np.abs(feet - feet0).max() < 1e-4                          # no slip, no sinking


def test_plant_plastic_landing_and_friction_cone_when_pushed():
    model, dyn, q = _standing()
    q[1] += 0.005                     # 5 mm above the ground, falling at 0.5 m/s
    v = np.zeros(9); v[1] = -0.5
    plant = WalkerPlant(PinDynamics(model), mu=0.3)
    landed = None
    for k in range(200):
        tau = np.zeros(9)
        fx = 400.0 if k > 50 else 0.0   # a hard horizontal shove on the base: more than mu allows
        tau[0] = fx
        q, v = plant.step(q, v, tau)
        for p, f in plant.last["forces"].items():
            assert f[1] >= -1e-6 and abs(f[0]) <= 0.3 * f[1] * (1 + 1e-5) + 1e-5
        dyn.kinematics(q)
        if landed is None and plant.last["forces"]["heel_r"][1] > 1.0:
            landed = k
            assert abs(dyn.frame_pos("heel_r")[1]) < 1e-5   # arrives on the ground (to O(dt^2))
        if landed is not None and landed < k < 50 and plant.last["forces"]["heel_r"][1] > 1.0:
            vz = (dyn.frame_jac("heel_r") @ v)[1]
            assert vz > -1e-5                                # no sinking while in contact
            if k == landed + 1:
                # plastic: the 0.5 m/s approach is killed, no bounce (a sliding point keeps the small
                # mu |v_t| separation velocity of the convex contact model)
                assert abs(vz) < 1e-2
    assert landed is not None and landed < 50
    dyn.kinematics(q)
    assert dyn.frame_pos("heel_r")[1] > -2e-3        # no deep penetration
    assert v[0] > 0.05                              # it slides: friction is bounded by mu


def test_controller_module_does_not_import_pinocchio():
    import ast
    from pathlib import Path
    import p2us_pin.controllers.walker_qp as qc
    tree = ast.parse(Path(qc.__file__).read_text())
    mods = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            mods |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            mods.add((node.module or "").split(".")[0] if node.level == 0 else "relative")
    assert mods <= {"numpy", "proxsuite", "time", "__future__"}, mods


def test_bad_walk_config_raises_value_error(tmp_path):
    import pytest
    from p2us_pin.families.walker import run_walk
    head = '[scenario]\nkind = "walker_walk"\nname = "w"\n'
    for text, key in [('[walk]\nsteps = 0\n', "walk.steps"), ('[control]\nkp = "stiff"\n', "control.kp"),
                      ('[walk]\ntrajectory = "nope.npz"\n', "walk.trajectory")]:
        p = tmp_path / "w.toml"
        p.write_text(head + text)
        with pytest.raises(ValueError, match=key.replace(".", r"\.")):
            run_walk(p, None)
