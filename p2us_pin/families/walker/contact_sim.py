"""Planar walker plant: rigid unilateral contacts with Coulomb friction at heel and toe points.

Velocity-level time stepping (semi-implicit Euler), independent of the controller.  Per step:

    v_free = v + dt M^-1 (tau - h)
    impulses p (per point (p_x, p_z)) minimise  1/2 p^T G p + p^T c,   G = J M^-1 J^T,   c = J v_free + b
    subject to the friction pyramid |p_x| <= mu p_z (so p_z >= 0)            [proxsuite dense QP]
    v+ = v_free + M^-1 J^T p,  q+ = q + dt v+

The optimality conditions make the post-step contact velocity zero for every sticking point and give
plastic impacts at touch-down; a point leaves when its impulse vanishes.  This is the convex
(Anitescu-type) relaxation of the Coulomb contact problem: a sliding point receives a small normal
separation velocity mu |v_t|; walking contacts here stick.  b adds a penetration correction on the normal
rows (b_z = phi / dt for phi >= 0, i.e. no penetration at the next step, and beta phi / dt for phi < 0).
Candidate points are those with height phi below ``margin``.
"""
from __future__ import annotations

import numpy as np
import proxsuite

from .model import PinDynamics

POINTS = ("heel_r", "toe_r", "heel_l", "toe_l")


class WalkerPlant:
    def __init__(self, dyn: PinDynamics, mu: float = 0.6, dt: float = 1e-3, margin: float = 0.01,
                 beta: float = 0.2, points=POINTS):
        self.dyn = dyn
        self.mu = mu
        self.dt = dt
        self.margin = margin
        self.beta = beta
        self.points = tuple(points)
        self._qps = {}
        self.last = {}

    def _qp(self, n):
        qp = self._qps.get(n)
        if qp is None:
            qp = proxsuite.proxqp.dense.QP(n, 0, n)
            qp.settings.eps_abs = 1e-10
            qp.settings.max_iter = 500
            qp.settings.verbose = False
            self._qps[n] = qp = [qp, False]
        return qp

    def step(self, q, v, tau_full, f_ext=None):
        """One step; ``tau_full`` (nv) generalised forces; ``f_ext`` optional extra generalised force.
        Returns (q+, v+) and stores contact data in ``self.last``."""
        dyn, dt = self.dyn, self.dt
        h = dyn.nle(q, v)
        dyn.kinematics(q)
        tau = tau_full if f_ext is None else tau_full + f_ext
        Minv = dyn.mass_inv(q)
        v_free = v + dt * (Minv @ (tau - h))
        act, Js, phis = [], [], []
        pos = {p: dyn.frame_pos(p) for p in self.points}
        for p in self.points:
            z = pos[p][1]
            if z < self.margin:
                act.append(p)
                Js.append(dyn.frame_jac(p))
                phis.append(z)
        forces = {p: np.zeros(2) for p in self.points}
        if act:
            J = np.vstack(Js)
            G = J @ Minv @ J.T
            c = J @ v_free
            for i, phi in enumerate(phis):
                c[2 * i + 1] += phi / dt if phi >= 0 else self.beta * phi / dt
            n = 2 * len(act)
            C = np.zeros((n, n))
            for i in range(len(act)):
                C[2 * i, 2 * i:2 * i + 2] = [-1.0, self.mu]
                C[2 * i + 1, 2 * i:2 * i + 2] = [1.0, self.mu]
            H = G + 1e-9 * np.eye(n)
            entry = self._qp(n)
            qp, init = entry
            lo, up = np.zeros(n), np.full(n, 1e20)
            if not init:
                qp.init(H, c, None, None, C, lo, up)
                entry[1] = True
            else:
                qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
                qp.update(H, c, None, None, C, lo, up)
            qp.solve()
            pimp = qp.results.x.copy()
            v_new = v_free + Minv @ (J.T @ pimp)
            for i, p in enumerate(act):
                forces[p] = pimp[2 * i:2 * i + 2] / dt
        else:
            v_new = v_free
        q_new = q + dt * v_new
        self.last = {"forces": forces, "active": act, "pos": pos}
        return q_new, v_new
