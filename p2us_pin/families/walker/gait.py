"""Periodic heel-strike / toe-off gait of walker.urdf by multi-domain direct collocation.

One step (right leg stance, left leg swing), domains in fixed order:

1. ``flat``   single support on the flat right foot (heel + toe forces; rows heel x, z and toe z held),
2. ``toe``    single support on the right toe (right heel lifts: no impact),
3. ``double`` double support right toe + left heel, entered by the left **heel strike** (plastic impact
   with the right toe and left heel held), left by the left **toe strike** (plastic impact with the left
   foot flat; the right toe lifts off, its post-impact normal velocity >= 0),

then the left/right relabel: x(0) = relabel(x+(end)) - (step length, 0, ...).  Durations are free within
bounds, the speed (step length / step time) is imposed.  Path constraints: friction cone and f_z >= 0 per
contact point (so the centre of pressure lies between heel and toe), swing-foot clearance, HAT pitch,
knee (no hyperextension: URDF lower limit 0), joint, rate and torque limits from the URDF.
Objectives: ``effort`` (sum u^2 dt per metre), ``work`` (sum |u v| dt per metre with slacks) + a small
effort term, optional ``time_weight`` * step time.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .collocation import Domain, MultiDomainCollocation, local_errors
from .models import ACTUATED, joint_index, walker_relabel, walker_robot
from .symbolic import SymbolicModel

FRAMES = ["heel_r", "toe_r", "heel_l", "toe_l", "hat"]


@dataclass
class GaitSpec:
    speed: float = 1.25                 # m/s
    mu: float = 0.6                     # friction coefficient
    clearance: float = 0.02             # m, swing foot mid-swing clearance
    pitch_max_deg: float = 10.0         # HAT pitch bound
    N: tuple = (12, 8, 6)               # segments per domain flat / toe / double
    T_bounds: tuple = ((0.15, 0.45), (0.08, 0.30), (0.06, 0.20))
    T_guess: tuple = (0.30, 0.14, 0.11)
    L_bounds: tuple = (0.4, 0.9)
    objective: str = "effort"           # effort | work
    time_weight: float = 0.0
    baumgarte: float = 20.0             # 1/s, contact stabilisation in the NLP (see collocation)
    accel_weight: float = 1e-3          # weight of sum a_joint^2 dt (damps light-foot flailing)
    method: str = "trapezoid"
    torque_scale: float = 1.0           # multiply URDF effort limits


class WalkerGaitProblem:
    def __init__(self, spec: GaitSpec, opts=None, robot=None):
        self.spec = spec
        robot = robot if robot is not None else walker_robot()
        if tuple(robot.actuated_joints) != ACTUATED:
            raise ValueError(f"walker gait: the robot must actuate {ACTUATED}, got {robot.actuated_joints}")
        self.robot = robot
        model = robot.model
        self.model = model
        sym = SymbolicModel(model, FRAMES)
        B = robot.B
        self.B = B
        nv = model.nv
        ia = lambda n: joint_index(robot, n)
        qlb = model.lowerPositionLimit.copy()
        qub = model.upperPositionLimit.copy()
        qlb[1], qub[1] = 0.6, 1.1
        pm = np.deg2rad(spec.pitch_max_deg)
        qlb[2], qub[2] = -pm, pm
        vlim = model.velocityLimit.copy()
        ulim = np.array([model.effortLimit[ia(n)] for n in ACTUATED]) * spec.torque_scale
        N1, N2, N3 = spec.N
        doms = [
            Domain("flat", N1, tuple(spec.T_bounds[0]), ("heel_r", "toe_r"),
                   (("heel_r", ("x", "z")), ("toe_r", ("z",))), spec.T_guess[0]),
            Domain("toe", N2, tuple(spec.T_bounds[1]), ("toe_r",), (("toe_r", ("x", "z")),), spec.T_guess[1]),
            Domain("double", N3, tuple(spec.T_bounds[2]), ("toe_r", "heel_l"),
                   (("toe_r", ("x", "z")), ("heel_l", ("x", "z"))), spec.T_guess[2]),
        ]
        c = MultiDomainCollocation(sym, B, doms, spec.method, (qlb, qub), (-vlim, vlim), (-ulim, ulim),
                                   mu=spec.mu, baumgarte=spec.baumgarte)
        self.col = c
        nl = c.nlp
        mu = spec.mu
        z = lambda fr, q: c.pos(fr, q)[2]
        vz = lambda fr, q, v: c.point_vel(fr, q, v)[2]

        toe_x = 0.21       # heel -> toe distance of the flat foot (heel at x = 0)
        k1, t1 = c.add_domain(0, 0.0, None, {("heel_r", "x"): 0.0, ("heel_r", "z"): 0.0, ("toe_r", "z"): 0.0})
        k2, t2 = c.add_domain(1, t1, (k1[-1].q, k1[-1].v), {("toe_r", "x"): toe_x, ("toe_r", "z"): 0.0})
        # heel strike of the left foot at the end of "toe"
        qa, va = k2[-1].q, k2[-1].v
        nl.eq(z("heel_l", qa), 0.0)
        nl.ineq(vz("heel_l", qa, va), ub=0.0)
        vpa = nl.var("v_plus_hs", nv, -20, 20, 0.0)
        imp_a = self._impact(c, qa, va, vpa, [("toe_r", ("x", "z")), ("heel_l", ("x", "z"))],
                             ["toe_r", "heel_l"], "hs")
        k3, t3 = c.add_domain(2, t2, (qa, vpa), {("toe_r", "x"): toe_x, ("toe_r", "z"): 0.0,
                                                 ("heel_l", "x"): c.pos("heel_l", qa)[0], ("heel_l", "z"): 0.0})
        # toe strike of the left foot at the end of "double"; right toe lifts off
        qb, vb = k3[-1].q, k3[-1].v
        nl.eq(z("toe_l", qb), 0.0)
        nl.ineq(vz("toe_l", qb, vb), ub=0.0)
        vpb = nl.var("v_plus_ts", nv, -20, 20, 0.0)
        imp_b = self._impact(c, qb, vb, vpb, [("heel_l", ("x", "z")), ("toe_l", ("z",))],
                             ["heel_l", "toe_l"], "ts")
        nl.ineq(vz("toe_r", qb, vpb), lb=0.0)
        self.imp = (imp_a, imp_b)
        self.v_plus = (vpa, vpb)
        # periodicity with relabel and step length
        P = ca.DM(walker_relabel(robot))
        L = nl.var("step_length", 1, spec.L_bounds[0], spec.L_bounds[1], spec.speed * sum(spec.T_guess))
        self.L = L
        shift = ca.vertcat(L, ca.DM.zeros(nv - 1))
        nl.eq(ca.mtimes(P, qb) - k1[0].q - shift)
        nl.eq(ca.mtimes(P, vpb) - k1[0].v)
        T_step = t3
        self.T_step = T_step
        nl.eq(L - spec.speed * T_step)
        # path constraints: clearance, non-penetration of lifted points
        for i, p in enumerate(k1):
            for fr in ("heel_l", "toe_l"):
                nl.ineq(z(fr, p.q), lb=spec.clearance if i >= N1 // 3 else 0.0)
        for i, p in enumerate(k2):
            for fr in ("heel_l", "toe_l"):
                nl.ineq(z(fr, p.q), lb=spec.clearance if (i <= (2 * N2) // 3 and fr == "toe_l") else 0.0)
            nl.ineq(z("heel_r", p.q), lb=0.0)
        for p in k3:
            nl.ineq(z("toe_l", p.q), lb=0.0)
            nl.ineq(z("heel_r", p.q), lb=0.0)
        # stance foot anchored: heel_r at x = 0 at the start (removes the x translation freedom)
        nl.eq(c.pos("heel_r", k1[0].q)[0], 0.0)
        # objective
        if spec.objective == "effort":
            J = c.integral(lambda p: ca.sumsqr(p.u))
        elif spec.objective == "work":
            J = 0
            for p in c.points:
                pw = ca.mtimes(ca.DM(B).T, p.v) * p.u
                sp = nl.var("s_pos", len(ACTUATED), 0, np.inf, 0.0)
                sn = nl.var("s_neg", len(ACTUATED), 0, np.inf, 0.0)
                nl.eq(sp - sn - pw)
                J = J + p.w * (ca.sum1(sp + sn) + 1e-3 * ca.sumsqr(p.u))
        else:
            raise ValueError(f"objective: must be 'effort' or 'work', got {spec.objective!r}")
        # tiny force regularisation (internal heel-toe force of a flat foot is otherwise free)
        J = J + 1e-6 * c.integral(lambda p: sum(ca.sumsqr(f) for f in p.f.values()))
        Bd = ca.DM(B)
        J = J + spec.accel_weight * c.integral(lambda p: ca.sumsqr(ca.mtimes(Bd.T, p.a)))
        self.J_raw = J
        J = J / L + spec.time_weight * T_step
        self.Jexpr = J
        c.build_solver(J, opts)

    @staticmethod
    def _impact(c, q, vm, vp, rows, impulse_frames, tag):
        nl = c.nlp
        M = c.sym.mass(q)
        res = ca.mtimes(M, vp - vm)
        imps = {}
        for fr in impulse_frames:
            lam = nl.var(f"imp_{tag}_{fr}", 2, [-500, 0], [500, 500], [0.0, 10.0])
            J = c.jac(fr)[1](q)
            res = res - ca.mtimes(J[0, :].T, lam[0]) - ca.mtimes(J[2, :].T, lam[1])
            nl.ineq(lam[0] - c.mu * lam[1], ub=0.0)
            nl.ineq(-lam[0] - c.mu * lam[1], ub=0.0)
            imps[fr] = lam
        nl.eq(res)
        for fr, rr in rows:
            pv = c.point_vel(fr, q, vp)
            for r in rr:
                nl.eq(pv[{"x": 0, "z": 2}[r]])
        return imps

    # --- initial guess from inverse kinematics of a nominal foot/hip schedule ---------------------
    def nominal_guess(self):
        spec = self.spec
        c = self.col
        nl = c.nlp
        _, _, w0, _, _ = nl.bounds()
        Ts = np.array(spec.T_guess)
        Tstep = Ts.sum()
        L = spec.speed * Tstep
        pts = {}
        names = dict()
        # time of every named state variable
        t0 = np.concatenate([[0], np.cumsum(Ts)])
        for di, d in enumerate(c.domains):
            h = Ts[di] / d.N
            for k in range(d.N + 1):
                names[f"{d.name}{k}"] = t0[di] + k * h
            for k in range(d.N):
                names[f"{d.name}m{k}"] = t0[di] + (k + 0.5) * h
        tt = np.linspace(0, Tstep, 81)
        qs, qprev = [], None
        for t in tt:
            qprev = self._ik(t / Tstep, L, Ts / Tstep, qprev)
            qs.append(qprev)
        Q = np.array(qs).T
        Qs = Q.copy()
        V = np.gradient(Qs, tt, axis=1)
        A = np.gradient(V, tt, axis=1)
        off = 0
        mg = 70.0 * 9.81
        for name, n in nl.names:
            key, _, tag = name.partition("_")
            if key in ("q", "v", "a") and tag in names:
                src = {"q": Q, "v": V, "a": A}[key]
                w0[off:off + n] = [np.interp(names[tag], tt, src[i]) for i in range(n)]
            elif key == "f":
                w0[off:off + n] = [0.0, mg / 2]
            elif name.startswith("T_"):
                w0[off] = Ts[[d.name for d in c.domains].index(name[2:])]
            elif name == "step_length":
                w0[off] = L
            elif name == "v_plus_hs":
                w0[off:off + n] = [np.interp(Ts[0] + Ts[1], tt, V[i]) for i in range(n)]
            elif name == "v_plus_ts":
                w0[off:off + n] = walker_relabel(self.robot).T @ V[:, 0]
            off += n
        return w0

    def _ik(self, s, L, frac, q_init=None):
        """Configuration at normalised step time s from a nominal schedule of feet and hip."""
        robot, model = self.robot, self.model
        s1, s2 = frac[0], frac[0] + frac[1]
        heel, toe, zc = np.array([-0.05, -0.06825]), np.array([0.16, -0.06825]), 0.0
        pitch_off = 0.50
        pitch_hs = -0.25

        def foot_points(ankle, th):
            R = np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
            return ankle + R @ heel, ankle + R @ toe

        def foot_about_toe(toe_pos, th):
            R = np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
            ankle = toe_pos - R @ toe
            return foot_points(ankle, th)

        def foot_about_heel(heel_pos, th):
            R = np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
            ankle = heel_pos - R @ heel
            return foot_points(ankle, th)
        # stance right foot: flat at ankle x = 0 until s1, then rotates about its toe to pitch_off at s = 1
        th_r = 0.0 if s <= s1 else pitch_off * (s - s1) / (1 - s1)
        hr, tr = foot_about_toe(np.array([0.16, 0.0]), th_r)
        # swing left foot: from toe-off pose (toe at -L + 0.16, pitch_off) to heel-strike pose at s2
        p0 = foot_about_toe(np.array([-L + 0.16, 0.0]), pitch_off)
        p1 = foot_about_heel(np.array([L - 0.05, 0.0]), pitch_hs)
        if s <= s2:
            r = s / s2
            th = pitch_off + (pitch_hs - pitch_off) * r
            a0 = p0[0] - np.array([[np.cos(pitch_off), np.sin(pitch_off)], [-np.sin(pitch_off), np.cos(pitch_off)]]) @ heel
            a1 = p1[0] - np.array([[np.cos(pitch_hs), np.sin(pitch_hs)], [-np.sin(pitch_hs), np.cos(pitch_hs)]]) @ heel
            ank = a0 + (a1 - a0) * (3 * r ** 2 - 2 * r ** 3)
            ank = ank + np.array([0.0, 0.06 * np.sin(np.pi * r)])
            hl, tl = foot_points(ank, th)
        else:
            r = (s - s2) / (1 - s2)
            hl, tl = foot_about_heel(np.array([L - 0.05, 0.0]), pitch_hs * (1 - r))
        hip = np.array([-0.32 * L + L * s, 0.84])
        targets = {"heel_r": hr, "toe_r": tr, "heel_l": hl, "toe_l": tl, "hat": hip}
        if q_init is None:
            q = np.zeros(model.nq)
            q[0], q[1] = hip
            q[[joint_index(robot, n) for n in ("knee_r", "knee_l")]] = 0.3
        else:
            q = q_init.copy()
        frames = list(targets)
        kn = [joint_index(robot, n) for n in ("knee_r", "knee_l")]
        for _ in range(100):
            Jall = robot.frame_jacobians(q, frames)[:, [0, 2], :]
            pos = [M.translation[[0, 2]] for M in robot.frame_placements(q, frames)]
            e, Js = [], []
            for k, fr in enumerate(frames):
                e.append(targets[fr] - pos[k])
                Js.append(Jall[k])
            e.append(np.array([0.0 - q[2]]))
            Js.append(np.eye(model.nv)[[2]])
            e = np.concatenate(e)
            Jm = np.vstack(Js)
            dq = np.linalg.solve(Jm.T @ Jm + 1e-3 * np.eye(model.nv), Jm.T @ e)
            dq *= min(1.0, 0.2 / (np.abs(dq).max() + 1e-12))
            q = np.clip(q + dq, model.lowerPositionLimit, model.upperPositionLimit)
            q[kn] = np.maximum(q[kn], 0.02)
            if np.linalg.norm(dq) < 1e-10:
                break
        return q

    def solve(self, w0=None):
        res = self.col.solve(self.nominal_guess() if w0 is None else w0)
        res["method"] = self.spec.method
        res["segments"] = list(self.spec.N)
        return res

    def analyse(self, res):
        """Gait figures and local errors."""
        c = self.col
        w = res["w"]
        tr = c.trajectory(w)
        errs = local_errors(self.robot, self.B, tr, c.domains, self.spec.method, rtol=1e-9, atol=1e-9)
        L = float(c.eval_expr(self.L, w)[0])
        T = float(c.eval_expr(self.T_step, w)[0])
        peak = np.max(np.abs(np.hstack([d["u"] for d in tr])), axis=1)
        margin = np.inf
        fz_min = np.inf
        for d in tr:
            for fr, f in d["f"].items():
                margin = min(margin, float(np.min(self.spec.mu * f[1] - np.abs(f[0]))))
                fz_min = min(fz_min, float(f[1].min()))
        drift = 0.0
        for d, dom in zip(tr, c.domains):
            for fr, _ in dom.vel_rows:
                zs = [float(self.robot.frame_placement(q, fr).translation[2]) for q in d["q"].T]
                drift = max(drift, max(abs(x) for x in zs))
        res.update({
            "local_errors": [e.tolist() for e in errs],
            "max_local_error": float(max(e.max() for e in errs)),
            "max_local_error_per_domain": [float(e.max()) for e in errs],
            "step_length_m": L, "step_time_s": T, "speed_mps": L / T,
            "domain_durations_s": [float(c.eval_expr(ca.SX(Td), w)[0]) for Td in c.T],
            "peak_torques_Nm": dict(zip(ACTUATED, peak.round(3).tolist())),
            "friction_cone_margin_N": margin, "min_normal_force_N": fz_min,
            "contact_height_drift_m": drift,
            "impulses_Ns": {tag: {fr: c.eval_expr(lam, w).tolist() for fr, lam in imp.items()}
                            for tag, imp in zip(("heel_strike", "toe_strike"), self.imp)},
        })
        return tr
