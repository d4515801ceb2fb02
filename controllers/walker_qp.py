"""Task-space inverse-dynamics QP controller (proxsuite dense, warm started), numpy + proxsuite only.

It never touches Pinocchio: each tick receives M, h, the planar contact-point Jacobians (rows x, z) and
the rows that hold the feet in contact with their drifts, all computed elsewhere.

Decision variables z = [a (nv), f (2 per contact point)] with f = (f_x, f_z) world-aligned.
* equalities:  unactuated rows of the dynamics  M_u a + h_u = J_c,u^T f       (nv - nu rows)
               no motion of each foot in contact  J_h a + dJ_h v = -kd J_h v   (3 rows for a flat foot:
               heel x, z and toe z, i.e. its planar 3 DOF; 2 rows for a foot on one point)
* inequalities: friction pyramid |f_x| <= mu f_z per point (hence f_z >= 0), torque limits on
               tau = M_a a + h_a - J_c,a^T f
* cost:        || a_task - a_des ||^2_W + w_f ||f - f_ref||^2 + reg ||z||^2 with a_task the HAT pitch and
               joint accelerations and a_des = a_ff + Kp (q_ref - q) + Kd (v_ref - v).
Torques are recovered from the actuated rows of the dynamics.
"""
from __future__ import annotations

import time

import numpy as np
import proxsuite


class WalkerQP:
    def __init__(self, nv: int, act_idx, tau_max, mu: float, w_task=None, w_force=1e-5, reg=1e-6,
                 eps=1e-6, max_iter=200):
        self.nv = nv
        self.act = np.asarray(act_idx, int)
        self.unact = np.array([i for i in range(nv) if i not in set(self.act.tolist())], int)
        self.tau_max = np.asarray(tau_max, float)
        self.mu = float(mu)
        self.w_task = np.ones(nv) if w_task is None else np.asarray(w_task, float)
        self.w_force = w_force
        self.reg = reg
        self.eps = eps
        self.max_iter = max_iter
        self._qps: dict = {}
        self.last_info = {}

    def _mode(self, nf, nh):
        """Per contact mode (numbers of force and held rows): QP object and constant blocks."""
        key = (nf, nh)
        m = self._qps.get(key)
        if m is None:
            nv = self.nv
            n = nv + nf
            nu, na = len(self.unact), len(self.act)
            npnt = nf // 2
            qp = proxsuite.proxqp.dense.QP(n, nu + nh, 2 * npnt + na)
            qp.settings.eps_abs = self.eps
            qp.settings.max_iter = self.max_iter
            qp.settings.verbose = False
            qp.settings.compute_timings = True
            C = np.zeros((2 * npnt + na, n))
            for i in range(npnt):
                C[2 * i, nv + 2 * i:nv + 2 * i + 2] = [-1.0, self.mu]      # mu fz - fx >= 0
                C[2 * i + 1, nv + 2 * i:nv + 2 * i + 2] = [1.0, self.mu]   # mu fz + fx >= 0
            H = np.zeros((n, n))
            H[:nv, :nv] = np.diag(self.w_task)
            H[nv:, nv:] = self.w_force * np.eye(nf)
            H += self.reg * np.eye(n)
            lo = np.zeros(2 * npnt + na)
            up = np.full(2 * npnt + na, 1e20)
            m = {"qp": qp, "init": False, "A": np.zeros((nu + nh, n)), "b": np.zeros(nu + nh), "C": C,
                 "H": H, "g": np.zeros(n), "lo": lo, "up": up, "npnt": npnt}
            self._qps[key] = m
        return m

    def solve(self, M, h, Jc, Jh, dJh_v, v, a_des, f_ref=None, kd_hold=20.0):
        """Jc: (2 nc, nv) point Jacobians (x, z per point); Jh, dJh_v: held rows.  Returns (tau, a, f)."""
        t0 = time.perf_counter()
        nv = self.nv
        nf = Jc.shape[0]
        nh = Jh.shape[0]
        m = self._mode(nf, nh)
        nu = len(self.unact)
        A, b, C, g, lo, up = m["A"], m["b"], m["C"], m["g"], m["lo"], m["up"]
        # equalities: unactuated dynamics rows, held contact rows
        A[:nu, :nv] = M[self.unact]
        A[:nu, nv:] = -Jc[:, self.unact].T
        b[:nu] = -h[self.unact]
        if nh:
            A[nu:, :nv] = Jh
            b[nu:] = -dJh_v - kd_hold * (Jh @ v)
        # inequalities: friction pyramid rows are constant; torque rows
        r0 = 2 * m["npnt"]
        C[r0:, :nv] = M[self.act]
        C[r0:, nv:] = -Jc[:, self.act].T
        ha = h[self.act]
        lo[r0:] = -self.tau_max - ha
        up[r0:] = self.tau_max - ha
        g[:nv] = -self.w_task * a_des
        g[nv:] = 0.0 if f_ref is None else -self.w_force * f_ref
        qp = m["qp"]
        if not m["init"]:
            qp.init(m["H"], g, A, b, C, lo, up)
            m["init"] = True
        else:
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            qp.update(None, g, A, b, C, lo, up)
        qp.solve()
        z = qp.results.x
        a, f = z[:nv].copy(), z[nv:].copy()
        tau = M[self.act] @ a + ha - Jc[:, self.act].T @ f
        self.last_info = {"status": str(qp.results.info.status), "iter": int(qp.results.info.iter),
                          "solve_us": float(qp.results.info.solve_time),
                          "tick_us": (time.perf_counter() - t0) * 1e6, "n": nv + nf}
        return np.clip(tau, -self.tau_max, self.tau_max), a, f
