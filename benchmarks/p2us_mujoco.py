"""The 3-[P2(US)] stepped by MuJoCo next to p2us-pin, same mechanism, spring and initial state.

The MJCF is generated from the Pinocchio model built from ``urdf/p2us.urdf`` (physical model): one
MuJoCo body per Pinocchio joint with the same placement, joint axis and inertia (mass, COM, full
inertia tensor), the platform on a free joint, and each of the 6 ``<loop>`` ball closures as an
``<equality><connect site1 site2>`` between sites at the two closing points. Each actuated slider
carries the linear spring of the p2us-pin run (joint ``stiffness`` / ``springref``): rest length
chosen so that the spring balances gravity at the mid-workspace pose p = (0.01, -0.01, -0.30) m,
k = 300 N/m, initial slider velocity 0.05 (1, -0.5, 0.3) m/s, no damping, gravity on, dt = 1 ms.

Reported (one JSON object per line): µs per step (median of timed repeats), the loop-closure error
(largest distance between two closing points over the run, m) and the energy drift
max|E - E0| / max(KE) for p2us-pin (RK4 + projection) and for MuJoCo (Euler, its default, and RK4
with MuJoCo's default soft-constraint parameters; Euler with stiff connect constraints, solref time
constant 2 dt), plus time ratios. Both engines start from the same state: the kinetic energies at
t = 0 and the total masses are printed and agree, which checks that the MJCF is the same mechanism.

Run: ``PYTHONPATH=. python benchmarks/p2us_mujoco.py [--duration 10] [--repeats 3]``.
"""

from __future__ import annotations

import argparse
import json
import time

import mujoco
import numpy as np
import pinocchio as pin

import p2us_pin as pp

POSE = np.array([0.01, -0.01, -0.30])  # m, mid-workspace
K_SPRING = 300.0  # N/m
VA0 = 0.05 * np.array([1.0, -0.5, 0.3])  # m/s
DT = 1e-3


def _f(x) -> str:
    return " ".join(f"{float(c):.17g}" for c in np.ravel(x))


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    q = pin.Quaternion(R)
    return np.array([q.w, q.x, q.y, q.z])


def _joint_xml(jm, name: str) -> str:
    sn = jm.shortname()
    if sn == "JointModelFreeFlyer":
        return f'<freejoint name="{name}"/>'
    if sn.startswith("JointModelPrismatic") or sn.startswith("JointModelP"):
        kind = "slide"
    elif sn.startswith("JointModelRevolute") or sn.startswith("JointModelR"):
        kind = "hinge"
    else:
        raise ValueError(f"joint '{name}' of type {sn} has no MJCF counterpart here")
    axis = np.asarray(jm.extract().axis, float) if sn.endswith("Unaligned") else np.eye(3)["XYZ".index(sn[-1])]
    return f'<joint name="{name}" type="{kind}" axis="{_f(axis)}" limited="false"/>'


def mjcf_from_robot(robot: pp.Robot, spring: pp.JointSpring | None = None, integrator: str = "Euler",
                    solref: str | None = None, solimp: str | None = None) -> str:
    """MJCF text of a p2us-pin Robot: tree bodies, joints, inertias, loop closures as connect sites.

    ``solref`` / ``solimp``: optional MuJoCo constraint softness of the connect equalities
    (default: MuJoCo's own, solref = "0.02 1", solimp = "0.9 0.95 0.001")."""
    soft = (f' solref="{solref}"' if solref else "") + (f' solimp="{solimp}"' if solimp else "")
    m = robot.model
    children: dict[int, list[int]] = {j: [] for j in range(m.njoints)}
    for j in range(1, m.njoints):
        children[m.parents[j]].append(j)
    sites: dict[int, list[str]] = {j: [] for j in range(m.njoints)}
    eq = []
    for i, (e1, e2) in enumerate(zip(robot._ends1, robot._ends2)):
        for k, e in ((1, e1), (2, e2)):
            sites[e.joint].append(f'<site name="loop{i}_{k}" pos="{_f(e.placement.translation)}" size="0.004"/>')
        eq.append(f'<connect name="{robot.loops[i].name}" site1="loop{i}_1" site2="loop{i}_2"{soft}/>')
    springs = {}
    if spring is not None:
        for n, k, r in zip(robot.actuated_joints, spring.k, spring.rest):
            springs[n] = f' stiffness="{float(k):.17g}" springref="{float(r):.17g}"'

    def body(j: int, indent: str) -> str:
        M = m.jointPlacements[j]
        Y = m.inertias[j]
        I = Y.inertia
        jx = _joint_xml(m.joints[j], m.names[j])
        if m.names[j] in springs:
            jx = jx.replace("/>", springs[m.names[j]] + "/>")
        s = f'{indent}<body name="b_{m.names[j]}" pos="{_f(M.translation)}" quat="{_f(_quat_wxyz(M.rotation))}">\n'
        s += f"{indent}  {jx}\n"
        s += (f'{indent}  <inertial pos="{_f(Y.lever)}" mass="{Y.mass:.17g}" '
              f'fullinertia="{_f([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}"/>\n')
        for st in sites[j]:
            s += f"{indent}  {st}\n"
        for c in children[j]:
            s += body(c, indent + "  ")
        return s + f"{indent}</body>\n"

    g = m.gravity.linear
    out = f'<mujoco model="{robot.name}">\n'
    out += f'  <option timestep="{DT}" gravity="{_f(g)}" integrator="{integrator}">\n'
    out += '    <flag contact="disable" energy="enable"/>\n  </option>\n  <worldbody>\n'
    for c in children[0]:
        out += body(c, "    ")
    out += "  </worldbody>\n  <equality>\n" + "".join(f"    {e}\n" for e in eq) + "  </equality>\n</mujoco>\n"
    return out


def mj_state_from_pin(robot: pp.Robot, mjm, q: np.ndarray, v: np.ndarray):
    """MuJoCo (qpos, qvel) of a Pinocchio state (joint-by-joint, by name)."""
    m, d = robot.model, robot.data
    pin.forwardKinematics(m, d, q)
    qpos, qvel = np.zeros(mjm.nq), np.zeros(mjm.nv)
    for j in range(1, m.njoints):
        jm = m.joints[j]
        jid = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_JOINT, m.names[j])
        a, b = mjm.jnt_qposadr[jid], mjm.jnt_dofadr[jid]
        if jm.shortname() == "JointModelFreeFlyer":
            oMi = d.oMi[j]
            qpos[a: a + 3] = oMi.translation
            qpos[a + 3: a + 7] = _quat_wxyz(oMi.rotation)
            vl = v[jm.idx_v: jm.idx_v + 6]  # local linear, local angular
            qvel[b: b + 3] = oMi.rotation @ vl[:3]
            qvel[b + 3: b + 6] = vl[3:]
        else:
            qpos[a] = q[jm.idx_q]
            qvel[b] = v[jm.idx_v]
    return qpos, qvel


def setup():
    robot = pp.load_robot("p2us")
    qa = robot.inverse_kinematics(POSE)
    q0 = robot.assemble(qa)
    G = robot.reduced_terms(q0, np.zeros(robot.nv)).G
    spring = pp.JointSpring(np.full(3, K_SPRING), qa + G / K_SPRING)
    v0 = robot.velocity_from_actuated(q0, VA0)
    return robot, spring, q0, v0


def run_ours(robot, spring, q0, v0, duration, repeats):
    walls = []
    for _ in range(repeats):
        log = pp.simulate(robot, None, duration, DT, q0, v0, spring=spring)
        walls.append(log.wall_s / log.meta["steps"])
    E = log.energy
    return {
        "engine": "p2us-pin", "integrator": "rk4+projection", "us_per_step": 1e6 * float(np.median(walls)),
        "loop_error_m": float(max(np.abs(robot.constraint_residual(q)).max() for q in log.q[:: 10])),
        "loop_error_m_every_step": float(log.residual.max()),
        "energy_drift": float(np.abs(E - E[0]).max() / log.kinetic.max()),
        "kinetic0_J": float(log.kinetic[0]), "duration_s": duration,
    }


def run_mujoco(robot, spring, q0, v0, duration, repeats, integrator, solref=None, solimp=None):
    mjm = mujoco.MjModel.from_xml_string(mjcf_from_robot(robot, spring, integrator, solref, solimp))
    mjd = mujoco.MjData(mjm)
    qpos0, qvel0 = mj_state_from_pin(robot, mjm, q0, v0)
    n = int(round(duration / DT))
    s1 = [mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_SITE, f"loop{i}_1") for i in range(len(robot.loops))]
    s2 = [mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_SITE, f"loop{i}_2") for i in range(len(robot.loops))]

    def reset():
        mujoco.mj_resetData(mjm, mjd)
        mjd.qpos[:], mjd.qvel[:] = qpos0, qvel0
        mujoco.mj_forward(mjm, mjd)

    walls = []
    for _ in range(repeats):  # timing: stepping only
        reset()
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(mjm, mjd)
        walls.append((time.perf_counter() - t0) / n)
    reset()  # instrumented run: closure error and energy at every step
    err = np.empty(n + 1)
    E = np.empty(n + 1)
    KE = np.empty(n + 1)
    for k in range(n + 1):
        if k:
            mujoco.mj_step(mjm, mjd)
            mujoco.mj_forward(mjm, mjd)  # energy and site positions at the new state
        err[k] = np.linalg.norm(mjd.site_xpos[s1] - mjd.site_xpos[s2], axis=1).max()
        E[k] = mjd.energy.sum()
        KE[k] = mjd.energy[1]
    return {
        "engine": f"mujoco {mujoco.__version__}", "integrator": integrator, "us_per_step": 1e6 * float(np.median(walls)),
        "loop_error_m": float(err.max()), "energy_drift": float(np.abs(E - E[0]).max() / KE.max()),
        "kinetic0_J": float(KE[0]), "mass_kg": float(mjm.body_mass.sum()), "duration_s": duration,
        "connect_solref": solref or "default 0.02 1", "connect_solimp": solimp or "default 0.9 0.95 0.001",
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    ap.add_argument("--repeats", type=int, default=3, help="timed repeats (median)")
    a = ap.parse_args(argv)
    robot, spring, q0, v0 = setup()
    ours = run_ours(robot, spring, q0, v0, a.duration, a.repeats)
    ours["mass_kg"] = robot.mass
    print(json.dumps(ours), flush=True)
    variants = [("Euler", None, None), ("RK4", None, None),
                ("Euler", "0.002 1", "0.99 0.999 0.001")]  # stiffest sensible: time constant 2 dt
    for integ, solref, solimp in variants:
        mj = run_mujoco(robot, spring, q0, v0, a.duration, a.repeats, integ, solref, solimp)
        mj["time_ratio_ours_over_mujoco"] = ours["us_per_step"] / mj["us_per_step"]
        mj["loop_error_ratio_mujoco_over_ours"] = mj["loop_error_m"] / max(ours["loop_error_m"], 1e-300)
        print(json.dumps(mj), flush=True)


if __name__ == "__main__":
    main()
