"""Kelly's five-link biped benchmark (shared/papers/walker.md) transcribed with :mod:`collocation`.

Single-support step of fixed duration T = 0.7 s and step length 0.5 m; stance ankle passive, four joint
torques bounded by 100 N m, joint rates by 20 rad/s, no knee hyperextension; heel strike is a perfectly
plastic impact of the swing foot computed on the floating extension of the model (``kelly5_floating.urdf``)
through M_e (v+ - v-) = J_e^T L, J_e v+ = 0 as NLP constraints; periodicity x(0) = relabel(x+(T)).
Objective: integral of sum u_j^2.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from .collocation import Domain, MultiDomainCollocation, local_errors, warm_start
from .models import kelly5_floating_robot, kelly5_relabel, kelly5_robot
from .symbolic import SymbolicModel

STEP_LENGTH = 0.5
STEP_TIME = 0.7
U_MAX = 100.0
V_MAX = 20.0
B = np.vstack([np.zeros((1, 4)), np.eye(4)])   # stance ankle passive (= the actuation of kelly5.urdf)


def initial_guess_states(n_pts_t: np.ndarray, T=STEP_TIME, L=STEP_LENGTH):
    """Interpolated guess: straight legs from the post-impact pose to the pre-impact pose."""
    a = np.arcsin(0.5 * L / 0.8)
    q_end = np.array([a, -0.05, -a + 0.05, -a, 0.05])
    q_start = kelly5_relabel() @ q_end
    s = n_pts_t / T
    q = q_start[:, None] + (q_end - q_start)[:, None] * s[None, :]
    v = np.repeat(((q_end - q_start) / T)[:, None], len(s), axis=1)
    return q, v


class Kelly5Problem:
    def __init__(self, method: str, N: int, T=STEP_TIME, L=STEP_LENGTH, opts=None):
        self.method, self.N, self.T, self.L = method, N, T, L
        self.robot, self.floating = kelly5_robot(), kelly5_floating_robot()
        if not np.array_equal(self.robot.B, B):
            raise ValueError("kelly5.urdf: the actuated joints must be the knees and hips (stance ankle passive)")
        sym = SymbolicModel(self.robot.model, ["swing_foot", "torso_top"])
        ext = SymbolicModel(self.floating.model, ["swing_foot"])
        dom = Domain("ss", N, T)
        qlb = np.full(5, -np.pi); qub = np.full(5, np.pi)
        qub[1] = 0.0          # stance knee: no hyperextension (q2 <= 0, knee ahead of the leg line)
        qlb[4] = 0.0          # swing knee: q5 >= 0
        c = MultiDomainCollocation(sym, B, [dom], method, (qlb, qub), (-V_MAX, V_MAX), (-U_MAX, U_MAX))
        self.col = c
        knots, _ = c.add_domain(0, 0.0)
        nl = c.nlp
        k0, kN = knots[0], knots[-1]
        # boundary conditions
        pN = c.pos("swing_foot", kN.q)
        nl.eq(pN[0], L)
        nl.eq(pN[2], 0.0)
        nl.ineq(c.point_vel("swing_foot", k0.q, k0.v)[2], lb=0.0)
        nl.ineq(c.point_vel("swing_foot", kN.q, kN.v)[2], ub=0.0)
        # heel-strike impact on the floating model: q_e = [0, 0, q], v_e- = [0, 0, v]
        qe = ca.vertcat(0, 0, kN.q)
        ve_m = ca.vertcat(0, 0, kN.v)
        ve_p = nl.var("v_plus", 7, -50, 50, 0.0)
        Lam = nl.var("impulse", 2, -1e3, 1e3, 0.0)
        Me = ext.mass(qe)
        Je = ext.frame("swing_foot", "jac")(qe)[[0, 2], :]
        nl.eq(ca.mtimes(Me, ve_p - ve_m) - ca.mtimes(Je.T, Lam))
        nl.eq(ca.mtimes(Je, ve_p))
        self.v_plus, self.impulse = ve_p, Lam
        # periodicity with the relabel
        R = ca.DM(kelly5_relabel())
        nl.eq(k0.q - ca.mtimes(R, kN.q))
        nl.eq(k0.v - ca.mtimes(R, ve_p[2:]))
        # objective
        self.J = c.integral(lambda p: ca.sumsqr(p.u))
        c.build_solver(self.J, opts)

    def default_guess(self):
        nl = self.col.nlp
        lbw, ubw, w0, _, _ = nl.bounds()
        # fill q/v by name with the interpolated guess
        t_of = {}
        h = self.T / self.N
        for k in range(self.N + 1):
            t_of[f"ss{k}"] = k * h
        for k in range(self.N):
            t_of[f"ssm{k}"] = (k + 0.5) * h
        off = 0
        for name, n in nl.names:
            if name.startswith("q_") or name.startswith("v_ss"):
                tag = name[2:]
                if tag in t_of:
                    q, v = initial_guess_states(np.array([t_of[tag]]), self.T, self.L)
                    w0[off:off + n] = (q if name[0] == "q" else v).ravel()
            off += n
        return w0

    def solve(self, w0=None):
        res = self.col.solve(self.default_guess() if w0 is None else w0)
        res["method"], res["segments"] = self.method, self.N
        return res

    def analyse(self, res):
        tr = self.col.trajectory(res["w"])
        errs = local_errors(self.robot, B, tr, self.col.domains, self.method)
        res["local_errors"] = errs[0]
        res["max_local_error"] = float(errs[0].max())
        res["impulse"] = self.col.eval_expr(self.impulse, res["w"]).tolist()
        res["v_plus"] = self.col.eval_expr(self.v_plus, res["w"]).tolist()
        return tr


def solve_kelly5(method: str, N: int, multistart: int = 0, seed: int = 0, coarse_N: int | None = None,
                 opts=None):
    """Solve the benchmark; optional coarse-to-fine warm start and seeded multi-start (best kept)."""
    import time as _t
    t0 = _t.perf_counter()
    prob = Kelly5Problem(method, N, opts=opts)
    build_s = _t.perf_counter() - t0
    w0 = None
    if coarse_N:
        cp = Kelly5Problem(method, coarse_N, opts=opts)
        cr = cp.solve()
        if cr["success"]:
            w0 = warm_start(prob.col, cp.col, cr["w"])
    best = prob.solve(w0)
    rng = np.random.default_rng(seed)
    base = prob.default_guess() if w0 is None else w0
    for _ in range(multistart):
        r = prob.solve(base + rng.normal(0, 0.1, base.shape) * (np.abs(base) + 0.1))
        if r["success"] and (not best["success"] or r["objective"] < best["objective"]):
            best = r
    best["build_s"] = build_s
    return prob, best
