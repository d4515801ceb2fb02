"""CasADi SX model generated automatically from a ``pinocchio.Model`` tree.

The recursive Newton-Euler algorithm is run over the model exactly as Pinocchio stores it (joint types,
joint placements, link inertias, frame placements, gravity), with CasADi SX scalars instead of floats.
Nothing here is a hand-derived equation of motion: every quantity is read from ``model`` and the tests
check M, nle, frame positions, Jacobians and dJ*v against Pinocchio to 1e-10.

Supported joint types: revolute and prismatic about/along a principal axis (JointModelR{X,Y,Z},
JointModelP{X,Y,Z}) -- the URDF models of this package only use those.  Spatial convention as in Pinocchio:
motion = [linear; angular], force = [force; moment], both expressed in the body frame.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

_AXES = {"X": 0, "Y": 1, "Z": 2}


def _cross(a, b):
    return ca.vertcat(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _rot(axis: int, c, s):
    R = ca.SX.eye(3)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R[i, i] = c
    R[j, j] = c
    R[i, j] = -s
    R[j, i] = s
    return R


class _SE3:
    """Rigid transform (R, p): maps coordinates in the child frame to the parent frame."""

    def __init__(self, R, p):
        self.R = R
        self.p = p

    def __mul__(self, other: "_SE3") -> "_SE3":
        return _SE3(ca.mtimes(self.R, other.R), ca.mtimes(self.R, other.p) + self.p)

    def act_point(self, x):
        return ca.mtimes(self.R, x) + self.p

    def inv_act_motion(self, v, w):
        """Motion (v, w) in the parent frame -> child frame."""
        Rt = self.R.T
        return ca.mtimes(Rt, v - _cross(self.p, w)), ca.mtimes(Rt, w)

    def act_force(self, f, n):
        """Force (f, n) in the child frame -> parent frame."""
        Rf = ca.mtimes(self.R, f)
        return Rf, _cross(self.p, Rf) + ca.mtimes(self.R, n)


def _const_se3(M: pin.SE3) -> _SE3:
    return _SE3(ca.SX(M.rotation), ca.SX(M.translation.reshape(3, 1)))


@dataclass
class SymbolicModel:
    """CasADi functions of a Pinocchio model (nq == nv required)."""

    model: pin.Model
    q: ca.SX
    v: ca.SX
    a: ca.SX
    rnea: ca.Function          # (q, v, a) -> tau
    mass: ca.Function          # q -> M
    nle: ca.Function           # (q, v) -> h = C v + g
    frame_names: tuple

    def __init__(self, model: pin.Model, frames: list[str] | None = None):
        if model.nq != model.nv:
            raise ValueError("symbolic model: only joints with nq == nv are supported")
        self.model = model
        nv = model.nv
        self.q = q = ca.SX.sym("q", nv)
        self.v = v = ca.SX.sym("v", nv)
        self.a = a = ca.SX.sym("a", nv)
        tau, oMi = self._rnea(q, v, a, with_gravity=True)
        self.rnea = ca.Function("rnea", [q, v, a], [tau], ["q", "v", "a"], ["tau"])
        M = ca.jacobian(tau, a)  # tau is affine in a: the Jacobian is exactly M(q)
        M = ca.substitute(M, ca.vertcat(v, a), ca.DM.zeros(2 * nv))
        self.mass = ca.Function("M", [q], [ca.simplify(M)], ["q"], ["M"])
        h = ca.substitute(tau, a, ca.DM.zeros(nv))
        self.nle = ca.Function("nle", [q, v], [h], ["q", "v"], ["h"])
        self._oMi = oMi
        names = frames if frames is not None else [f.name for f in model.frames]
        self.frame_names = tuple(names)
        self._frame_fun: dict[str, dict[str, ca.Function]] = {}
        for name in names:
            self._build_frame(name)

    # --- recursive algorithms over the model tree -------------------------------------------------
    def _joint(self, jid, qi):
        jm = self.model.joints[jid]
        sn = jm.shortname()
        if sn.startswith("JointModelR") and sn[-1] in _AXES:
            ax = _AXES[sn[-1]]
            R = _rot(ax, ca.cos(qi), ca.sin(qi))
            S = np.zeros(6)
            S[3 + ax] = 1.0
            return _SE3(R, ca.SX.zeros(3, 1)), S
        if sn.startswith("JointModelP") and sn[-1] in _AXES:
            ax = _AXES[sn[-1]]
            p = ca.SX.zeros(3, 1)
            p[ax] = qi
            S = np.zeros(6)
            S[ax] = 1.0
            return _SE3(ca.SX.eye(3), p), S
        raise ValueError(f"symbolic model: joint type {sn} of joint {self.model.names[jid]} not supported")

    def _rnea(self, q, v, a, with_gravity=True):
        model = self.model
        nj = model.njoints
        g = model.gravity.linear if with_gravity else np.zeros(3)
        oMi = [_SE3(ca.SX.eye(3), ca.SX.zeros(3, 1))] + [None] * (nj - 1)
        V = [(ca.SX.zeros(3, 1), ca.SX.zeros(3, 1))] + [None] * (nj - 1)
        A = [(ca.SX(-g.reshape(3, 1)), ca.SX.zeros(3, 1))] + [None] * (nj - 1)
        F = [None] * nj
        liM = [None] * nj
        Ss = [None] * nj
        for i in range(1, nj):
            par = model.parents[i]
            iv = model.joints[i].idx_v
            Xj, S = self._joint(i, q[iv])
            Ss[i] = S
            M = _const_se3(model.jointPlacements[i]) * Xj
            liM[i] = M
            oMi[i] = oMi[par] * M
            Sv, Sw = ca.SX(S[:3].reshape(3, 1)), ca.SX(S[3:].reshape(3, 1))
            vp, wp = M.inv_act_motion(*V[par])
            vi, wi = vp + Sv * v[iv], wp + Sw * v[iv]
            V[i] = (vi, wi)
            ap, awp = M.inv_act_motion(*A[par])
            # a_i = X a_par + S qdd + v_i x (S qd)
            cv = _cross(wi, Sv * v[iv]) + _cross(vi, Sw * v[iv])
            cw = _cross(wi, Sw * v[iv])
            A[i] = (ap + Sv * a[iv] + cv, awp + Sw * a[iv] + cw)
            # f_i = I a_i + v_i x* (I v_i)
            Y = model.inertias[i]
            m, c, Ic = Y.mass, ca.SX(Y.lever.reshape(3, 1)), ca.SX(Y.inertia)
            def inert(lin, ang):
                f = m * (lin - _cross(c, ang))
                return f, ca.mtimes(Ic, ang) + _cross(c, f)
            fa, na = inert(*A[i])
            fv, nv_ = inert(vi, wi)
            F[i] = [fa + _cross(wi, fv), na + _cross(wi, nv_) + _cross(vi, fv)]
        tau = ca.SX.zeros(model.nv, 1)
        for i in range(nj - 1, 0, -1):
            S = Ss[i]
            iv = model.joints[i].idx_v
            tau[iv] = ca.dot(ca.SX(S[:3]), F[i][0]) + ca.dot(ca.SX(S[3:]), F[i][1])
            par = model.parents[i]
            if par > 0:
                fp, np_ = liM[i].act_force(*F[i])
                F[par][0] = F[par][0] + fp
                F[par][1] = F[par][1] + np_
        return tau, oMi

    def _build_frame(self, name):
        model = self.model
        fid = model.getFrameId(name)
        if fid >= len(model.frames):
            raise ValueError(f"symbolic model: no frame named {name!r}")
        fr = model.frames[fid]
        oMf = self._oMi[fr.parentJoint] * _const_se3(fr.placement)
        p = oMf.p
        q, v = self.q, self.v
        J = ca.jacobian(p, q)                      # linear Jacobian, world-aligned (nq == nv, dq = v)
        dJv = ca.mtimes(ca.jacobian(ca.mtimes(J, v), q), v)   # classical acceleration drift d(J)/dt v
        # pitch about world y: R[0,2] = sin(theta), R[2,2] = cos(theta) for planar rotations about y
        theta = ca.atan2(oMf.R[0, 2], oMf.R[2, 2])
        Jth = ca.jacobian(theta, q)
        self._frame_fun[name] = {
            "pos": ca.Function(f"p_{name}", [q], [p]),
            "rot": ca.Function(f"R_{name}", [q], [oMf.R]),
            "jac": ca.Function(f"J_{name}", [q], [J]),
            "dJv": ca.Function(f"dJv_{name}", [q, v], [dJv]),
            "pitch": ca.Function(f"th_{name}", [q], [theta]),
            "jac_pitch": ca.Function(f"Jth_{name}", [q], [Jth]),
        }

    def frame(self, name: str, what: str) -> ca.Function:
        if name not in self._frame_fun:
            self._build_frame(name)
        return self._frame_fun[name][what]
