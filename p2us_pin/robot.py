"""The Robot model: one Pinocchio model, its loop-closure constraints and the reduced dynamics.

Notation (SI units throughout):

* ``q`` (nq), ``v`` (nv): full configuration and velocity of the kinematic tree;
* ``J_c(q)`` (nc x nv): constraint Jacobian of every loop closure, ``J_c v = 0``;
* ``qa``, ``va`` (na): actuated (= independent) coordinates; ``v = S(q) va`` with
  ``S = P_a^T - P_d^T J_d^{-1} J_a`` the null-space basis whose actuated rows are the identity;
* reduced dynamics in actuated coordinates (Lagrange-d'Alembert with ``S^T J_c^T = 0``)::

      M_r va' + C_r va + G_r = tau_a,
      M_r = S^T M S,  C_r = S^T (M Sdot + C S),  G_r = S^T g,

  with ``C`` Pinocchio's Coriolis matrix (``dM/dt - 2C`` skew), hence ``dM_r/dt - 2 C_r`` skew too.

The dynamics come from Pinocchio only (crba, Coriolis matrix, gravity, joint Jacobians and their
time variation, ``constraintDynamics``); nothing here is specific to one robot.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from .errors import AssemblyError, SingularityError, UnreachableError
from .urdf_io import LoopSpec, URDFDescription, read_urdf


class ReducedTerms:
    """Dynamics terms in actuated coordinates at one state (SI units).

    ``M`` (na x na), ``C`` (na x na, ``C @ va`` = Coriolis/centrifugal force), ``G`` (na,),
    ``J`` task Jacobian (``xd = J va``), ``Jdot`` its time derivative, ``S`` (nv x na) with
    ``v = S va`` and ``Sdot``. ``J`` and ``Jdot`` are formed on first access (controllers working
    in actuator space never pay for them).
    """

    __slots__ = ("M", "C", "G", "S", "Sdot", "_J", "_Jdot", "_Jf", "_dJf")

    def __init__(self, M, C, G, J, Jdot, S, Sdot, Jf=None, dJf=None):
        self.M, self.C, self.G, self.S, self.Sdot = M, C, G, S, Sdot
        self._J, self._Jdot, self._Jf, self._dJf = J, Jdot, Jf, dJf

    @property
    def J(self) -> np.ndarray:
        if self._J is None:
            self._J = self._Jf @ self.S
        return self._J

    @property
    def Jdot(self) -> np.ndarray:
        if self._Jdot is None:
            self._Jdot = self._dJf @ self.S + self._Jf @ self.Sdot
        return self._Jdot

    @property
    def na(self) -> int:
        return self.M.shape[0]

    def __repr__(self) -> str:
        return f"ReducedTerms(na={self.na}, M={self.M.tolist()}, G={self.G.tolist()})"


@dataclass
class _End:
    joint: int  # Pinocchio joint the closing frame is attached to
    placement: pin.SE3  # closing frame in the joint frame


#: (3, 9) map with (p @ _SKEW).reshape(3, 3) = -[p]x (minus the cross-product matrix of p)
_SKEW = -np.array(
    [[0, 0, 0, 0, 0, -1, 0, 1, 0], [0, 0, 1, 0, 0, 0, -1, 0, 0], [0, -1, 0, 1, 0, 0, 0, 0, 0]], dtype=float
)


def _cond1(A: np.ndarray, Ainv: np.ndarray) -> float:
    """1-norm condition number from a matrix and its inverse."""
    return float(np.abs(A).sum(axis=0).max() * np.abs(Ainv).sum(axis=0).max())


class Robot:
    """A robot from URDF: kinematic tree + loop closures + actuation + task frame.

    Use :func:`load_robot` to make one. The instance owns its ``pin.Data``; it is not thread safe.
    """

    #: Newton tolerance on the loop residual [m]
    assembly_tol = 1e-13
    #: condition number (1-norm) of the dependent constraint block / reduced M above which a state
    #: is reported singular. Over their actuator ranges p2us stays below ~700, stewart below ~60,
    #: the reduced M of ur5 / panda below ~300 / ~1000.
    singular_cond = 1e6

    def __init__(self, desc: URDFDescription, model: pin.Model | None = None):
        self.desc = desc
        self.name = desc.name or desc.path.stem
        self.model: pin.Model = model if model is not None else desc.model
        self.data: pin.Data = self.model.createData()
        m = self.model
        self.nq, self.nv = m.nq, m.nv
        # --- actuation ------------------------------------------------------------------------
        self.actuated_joints: list[str] = list(desc.actuated)
        jids = [m.getJointId(n) for n in self.actuated_joints]
        self.idx_qa = np.array([m.joints[j].idx_q for j in jids], dtype=int)
        self.idx_va = np.array([m.joints[j].idx_v for j in jids], dtype=int)
        self.na = len(jids)
        mask = np.ones(self.nv, bool)
        mask[self.idx_va] = False
        self.idx_vd = np.flatnonzero(mask)
        self.effort_limit = np.array([m.effortLimit[i] for i in self.idx_va])
        self.qa_lower = np.array([m.lowerPositionLimit[i] for i in self.idx_qa])
        self.qa_upper = np.array([m.upperPositionLimit[i] for i in self.idx_qa])
        # --- loops ----------------------------------------------------------------------------
        self.loops: list[LoopSpec] = list(desc.loops)
        self._ends1: list[_End] = []
        self._ends2: list[_End] = []
        self.constraint_models: list[pin.RigidConstraintModel] = []
        for lp in self.loops:
            e1, e2 = self._end(lp.link1, lp.placement1), self._end(lp.link2, lp.placement2)
            self._ends1.append(e1)
            self._ends2.append(e2)
            kind = pin.ContactType.CONTACT_3D if lp.type == "ball" else pin.ContactType.CONTACT_6D
            cm = pin.RigidConstraintModel(kind, m, e1.joint, e1.placement, e2.joint, e2.placement, pin.ReferenceFrame.LOCAL)
            cm.name = lp.name
            self.constraint_models.append(cm)
        self._is_weld = np.array([lp.type == "weld" for lp in self.loops], bool)
        self.nc = 3 * len(self.loops) + 3 * int(self._is_weld.sum())
        ends = self._ends1 + self._ends2
        self._end_joint = np.array([e.joint for e in ends], dtype=int)
        self._end_local = np.array([e.placement.translation for e in ends]).reshape(-1, 3)
        self._support_mask = np.zeros((m.njoints, self.nv), bool)
        for j in range(1, m.njoints):
            for k in m.supports[j][1:]:
                jm = m.joints[k]
                self._support_mask[j, jm.idx_v: jm.idx_v + jm.nv] = True
        self._end_mask = self._support_mask[self._end_joint] if len(ends) else np.zeros((0, self.nv), bool)
        self._end_mask3 = np.repeat(self._end_mask[:, None, :].astype(float), 3, axis=1)
        nl, E = len(self.loops), len(ends)
        # rows of point 2 - point 1 for each loop, as a (3 nl x 3 E) signed selection
        self._diff = np.zeros((3 * nl, 3 * E))
        for i in range(nl):
            self._diff[3 * i: 3 * i + 3, 3 * (nl + i): 3 * (nl + i) + 3] = np.eye(3)
            self._diff[3 * i: 3 * i + 3, 3 * i: 3 * i + 3] = -np.eye(3)
        wi = [i for i, lp in enumerate(self.loops) if lp.type == "weld"]
        self._weld_rows = self._diff[np.concatenate([np.arange(3 * i, 3 * i + 3) for i in wi])] if wi else None
        cms, cds = pin.StdVec_RigidConstraintModel(), pin.StdVec_RigidConstraintData()
        for cm in self.constraint_models:
            cms.append(cm)
            cds.append(cm.createData())
        # Pinocchio's own vectors: passing Python lists costs ~30 us of conversion per call
        self.constraint_models, self.constraint_datas = cms, cds
        self._S0 = np.zeros((self.nv, self.na))
        self._S0[self.idx_va] = np.eye(self.na)
        self._Sd0 = np.zeros((self.nv, self.na))
        self._ujoints = sorted(set(int(j) for j in self._end_joint))
        self._end_u = np.array([self._ujoints.index(int(j)) for j in self._end_joint], dtype=int)
        if len(self.constraint_models):
            pin.initConstraintDynamics(m, self.data, self.constraint_models, self.constraint_datas)
        self.prox = pin.ProximalSettings(1e-13, 1e-12, 30)
        # limb of each loop: the actuated joint that supports its closing frames
        self.loop_limb: list[str] = []
        for e1, e2 in zip(self._ends1, self._ends2):
            sup = set(m.supports[e1.joint]) | set(m.supports[e2.joint])
            names = [n for n, j in zip(self.actuated_joints, jids) if j in sup]
            self.loop_limb.append(names[0] if names else "?")
        # --- task frame -----------------------------------------------------------------------
        if desc.task_link is not None:
            fid = m.getFrameId(desc.task_link, pin.BODY)
        else:  # serial robot: the last body frame
            fid = max(i for i, f in enumerate(m.frames) if f.type == pin.FrameType.BODY)
        self.task_frame_id = fid
        self.task_link = m.frames[fid].name
        self.task_type = desc.task_type
        self._task_joint = m.frames[fid].parentJoint
        self._task_local = m.frames[fid].placement
        self.nx = 3 if self.task_type == "position" else 6
        # --- home pose ------------------------------------------------------------------------
        self.q_neutral = pin.neutral(m)
        self.q_home = self.q_neutral.copy()
        if self.loops:
            # home: the task frame where the tree's neutral configuration puts it (for a floating
            # platform, its joint origin), every loop closed; else the actuation of the neutral pose
            try:
                self.q_home = self.full_inverse_kinematics(self.task_position(self.q_neutral), self.q_neutral)
            except UnreachableError:
                self.q_home = self._newton(self.q_neutral.copy(), fixed=self.idx_va, label="home pose")
        self._limbs = None  # closed-form inverse kinematics, built on demand (see limbs.py)

    # ---------------------------------------------------------------------------------------------
    def _end(self, link: str, placement: pin.SE3) -> _End:
        fid = self.model.getFrameId(link, pin.BODY)
        f = self.model.frames[fid]
        return _End(f.parentJoint, f.placement * placement)

    @property
    def mass(self) -> float:
        """Total mass of every body [kg]."""
        return float(sum(self.model.inertias[j].mass for j in range(1, self.model.njoints)))

    def copy_with_model(self, model: pin.Model) -> "Robot":
        """A new Robot on another model with the same topology (e.g. with scaled inertias)."""
        return Robot(self.desc, model)

    def scaled(self, factors: np.ndarray | dict[str, float] | float) -> "Robot":
        """A copy whose body masses and inertias are multiplied by per-joint-body factors.

        ``factors``: a scalar, an array of length ``njoints - 1`` (one per moving body, in Pinocchio
        joint order), or a dict ``{link_or_joint_name: factor}``.
        """
        model = copy.deepcopy(self.model)
        nb = model.njoints - 1
        if np.isscalar(factors):
            f = np.full(nb, float(factors))
        elif isinstance(factors, dict):
            f = np.ones(nb)
            for k, val in factors.items():
                f[self.body_index(k) - 1] = float(val)
        else:
            f = np.asarray(factors, float)
            if f.shape != (nb,):
                raise ValueError(f"need {nb} inertia factors (one per moving body), got {f.shape}")
        for j in range(1, model.njoints):
            Y = model.inertias[j]
            model.inertias[j] = pin.Inertia(Y.mass * f[j - 1], Y.lever, Y.inertia * f[j - 1])
        return self.copy_with_model(model)

    def body_index(self, name: str) -> int:
        """Pinocchio joint index of the body named by a joint name or a link name."""
        m = self.model
        if m.existJointName(name):
            return m.getJointId(name)
        if m.existFrame(name):
            return m.frames[m.getFrameId(name)].parentJoint
        raise KeyError(f"no joint or link named '{name}'")

    def body_names(self) -> list[str]:
        """Name of the child link of every moving joint (Pinocchio joint order)."""
        out = []
        for j in range(1, self.model.njoints):
            fr = [f.name for f in self.model.frames if f.parentJoint == j and f.type == pin.FrameType.BODY]
            out.append(fr[0] if fr else self.model.names[j])
        return out

    # ------------------------------------------------------------------------- kinematics of loops
    def _end_points(self) -> np.ndarray:
        """World positions of every closing frame (needs data.oMi up to date), shape (2 nl, 3)."""
        oMi = self.data.oMi
        H = np.array([oMi[j].homogeneous for j in self._ujoints])[self._end_u]
        self._P = H[:, :3, 3] + (H[:, :3, :3] @ self._end_local[:, :, None])[:, :, 0]
        return self._P

    def _residual_from_data(self) -> np.ndarray:
        """Residual from data.oMi; leaves the closing points in ``self._P`` for the Jacobian."""
        nl = len(self.loops)
        if nl == 0:
            return np.zeros(0)
        P = self._end_points()
        r = [self._diff @ P.ravel()]
        for i in np.flatnonzero(self._is_weld):
            R1 = (self.data.oMi[self._ends1[i].joint] * self._ends1[i].placement).rotation
            R2 = (self.data.oMi[self._ends2[i].joint] * self._ends2[i].placement).rotation
            r.append(pin.log3(R1.T @ R2))
        return np.concatenate(r)

    def constraint_residual(self, q: np.ndarray) -> np.ndarray:
        """Loop-closure residual (nc,): point 2 - point 1 in world [m], then log3 of the weld rotations."""
        pin.forwardKinematics(self.model, self.data, q)
        return self._residual_from_data()

    def _jacobians_from_data(self, with_dot: bool, v: np.ndarray | None = None, reuse_points: bool = False):
        """Constraint Jacobian (nc x nv) [and its time derivative] from data.J / data.dJ / data.oMi.

        For a closing point p on body b, with data.J the WORLD-frame joint Jacobian (linear part at
        the world origin), J_p = mask_b * (J_lin - [p]x J_ang) and, with p' = J_p v,
        dJ_p/dt = mask_b * (dJ_lin - [p]x dJ_ang - [p']x J_ang). ``reuse_points``: the closing points
        of the last :meth:`_residual_from_data` are current.
        """
        if self.nc == 0:
            z = np.zeros((0, self.nv))
            return z, (z.copy() if with_dot else None)
        Jw = self.data.J
        Jl, Ja = Jw[:3], Jw[3:]
        P = self._P if reuse_points else self._end_points()
        E = len(P)
        negsk = (P @ _SKEW).reshape(E, 3, 3)
        Jp = (Jl + negsk @ Ja) * self._end_mask3  # (E, 3, nv)
        Jc = self._diff @ Jp.reshape(3 * E, self.nv)
        if self._weld_rows is not None:
            Jang = Ja * self._end_mask3
            Jc = np.vstack([Jc, self._weld_rows @ Jang.reshape(3 * E, self.nv)])
        if not with_dot:
            return Jc, None
        dJ = self.data.dJ
        Pd = Jp @ v  # (E, 3) point velocities
        negskd = (Pd @ _SKEW).reshape(E, 3, 3)
        dJp = (dJ[:3] + negsk @ dJ[3:] + negskd @ Ja) * self._end_mask3
        dJc = self._diff @ dJp.reshape(3 * E, self.nv)
        if self._weld_rows is not None:
            dJang = dJ[3:] * self._end_mask3
            dJc = np.vstack([dJc, self._weld_rows @ dJang.reshape(3 * E, self.nv)])
        return Jc, dJc

    def constraint_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Constraint Jacobian J_c (nc x nv) with d(residual)/dt = J_c v on the manifold."""
        pin.computeJointJacobians(self.model, self.data, q)
        return self._jacobians_from_data(False)[0]

    def _newton(self, q: np.ndarray, fixed: np.ndarray, label: str, max_iter: int = 60) -> np.ndarray:
        """Close every loop by Newton on the residual, moving all velocity directions except ``fixed``."""
        free = np.setdiff1d(np.arange(self.nv), fixed)
        r = self.constraint_residual(q)
        nr = np.abs(r).max() if len(r) else 0.0
        for _ in range(max_iter):
            if nr < self.assembly_tol:
                return q
            pin.computeJointJacobians(self.model, self.data, q)
            Jc = self._jacobians_from_data(False)[0][:, free]
            dx = np.linalg.lstsq(Jc, -r, rcond=None)[0]
            step = 1.0
            while True:
                dv = np.zeros(self.nv)
                dv[free] = step * dx
                q_try = pin.integrate(self.model, q, dv)
                r_try = self.constraint_residual(q_try)
                n_try = np.abs(r_try).max()
                if n_try < nr or step < 1e-3:
                    break
                step *= 0.5
            if not np.isfinite(n_try) or (n_try >= nr and step < 1e-3):
                break
            q, r, nr = q_try, r_try, n_try
        if nr < 1e-9:  # converged to round-off but not below the strict tolerance
            return q
        worst = int(np.argmax(np.abs(r).reshape(-1, 3).max(axis=1))) if len(self.loops) else 0
        worst = min(worst, len(self.loops) - 1)
        raise AssemblyError(
            f"cannot close the loops for the {label}: limb '{self.loop_limb[worst]}' (loop "
            f"'{self.loops[worst].name}') stays {np.abs(r).reshape(-1, 3)[worst].max():.3g} m open; "
            "the actuation is probably outside the workspace"
        )

    # ------------------------------------------------------------------------------- public kinematics
    def actuated(self, q: np.ndarray) -> np.ndarray:
        """Actuated coordinates qa of a full configuration."""
        return np.asarray(q)[self.idx_qa].copy()

    def forward_kinematics(self, qa: np.ndarray, guess: np.ndarray | None = None) -> np.ndarray:
        """Full configuration closing every loop for actuated coordinates ``qa`` (Newton).

        ``guess`` selects the assembly mode (default: the home pose). Raises :class:`AssemblyError`.
        """
        qa = np.asarray(qa, float).reshape(self.na)
        out = np.flatnonzero((qa < self.qa_lower - 1e-12) | (qa > self.qa_upper + 1e-12))
        if len(out):
            i = int(out[0])
            raise AssemblyError(
                f"cannot assemble: limb '{self.actuated_joints[i]}' is asked for {qa[i]:.6g}, outside its "
                f"actuator range [{self.qa_lower[i]:g}, {self.qa_upper[i]:g}]"
            )
        q = (self.q_home if guess is None else np.asarray(guess, float)).copy()
        q[self.idx_qa] = qa
        if not self.loops:
            return q
        return self._newton(q, fixed=self.idx_va, label=f"actuation qa={np.round(qa, 6).tolist()}")

    def assemble(self, qa: np.ndarray, guess: np.ndarray | None = None) -> np.ndarray:
        """Alias of :meth:`forward_kinematics`: the full configuration closing every loop for qa."""
        return self.forward_kinematics(qa, guess)

    def task_position(self, q: np.ndarray) -> np.ndarray:
        """Task-space position (3,) or pose (6,: position and Pinocchio roll-pitch-yaw) of the task frame."""
        pin.forwardKinematics(self.model, self.data, q)
        M = self.data.oMi[self._task_joint] * self._task_local
        if self.task_type == "position":
            return M.translation.copy()
        return np.concatenate([M.translation, pin.rpy.matrixToRpy(M.rotation)])

    def limbs(self):
        """Closed-form inverse kinematics of the limbs (see :mod:`p2us_pin.limbs`), or None."""
        if self._limbs is None:
            from .limbs import LimbIK

            self._limbs = LimbIK.detect(self) or False
        return self._limbs or None

    def inverse_kinematics(self, x: np.ndarray, guess: np.ndarray | None = None) -> np.ndarray:
        """Actuated coordinates reaching task pose ``x``: closed form where the limbs allow it,
        else Newton on the loop residual with the task frame held at ``x``.

        Raises :class:`UnreachableError` naming the limb.
        """
        x = np.asarray(x, float).reshape(self.nx)
        lim = self.limbs()
        if lim is not None:
            return lim.inverse_kinematics(x)
        return self.actuated(self.full_inverse_kinematics(x, guess))

    def full_inverse_kinematics(self, x: np.ndarray, guess: np.ndarray | None = None) -> np.ndarray:
        """Full configuration with the task frame at ``x`` and every loop closed (Newton)."""
        x = np.asarray(x, float).reshape(self.nx)
        q = (self.q_home if guess is None else guess).copy()
        r_task = lambda qq: self._task_error(qq, x)  # noqa: E731
        for _ in range(60):
            e = np.concatenate([self.constraint_residual(q), r_task(q)])
            if np.abs(e).max() < self.assembly_tol:
                return q
            pin.computeJointJacobians(self.model, self.data, q)
            Jc = self._jacobians_from_data(False)[0]
            Jt = self._task_jacobian_full()
            dv = np.linalg.lstsq(np.vstack([Jc, Jt]), -e, rcond=None)[0]
            q = pin.integrate(self.model, q, dv)
        if np.abs(e).max() < 1e-9:
            return q
        raise UnreachableError(f"task pose {np.round(x, 6).tolist()} is not reachable (residual {np.abs(e).max():.3g})")

    def _task_error(self, q, x):
        pin.forwardKinematics(self.model, self.data, q)
        M = self.data.oMi[self._task_joint] * self._task_local
        if self.task_type == "position":
            return M.translation - x[:3]
        Rd = pin.rpy.rpyToMatrix(x[3:])
        return np.concatenate([M.translation - x[:3], pin.log3(Rd.T @ M.rotation)])

    def _task_jacobian_full(self) -> np.ndarray:
        """Task frame Jacobian (nx x nv) from data.J: linear velocity; angular (world) for poses."""
        J = pin.getFrameJacobian(self.model, self.data, self.task_frame_id, pin.LOCAL_WORLD_ALIGNED)
        return J[:3] if self.task_type == "position" else J

    # ------------------------------------------------------------------------------- velocities
    def null_space(self, q: np.ndarray) -> np.ndarray:
        """S (nv x na) with v = S va for every loop-consistent velocity."""
        return self._null_space_from(self.constraint_jacobian(q), check=False)[0]

    def _null_space_from(self, Jc: np.ndarray, check: bool = True):
        """(S, Jd^-1) from the constraint Jacobian: S_a = I, S_d = -Jd^-1 Ja (least squares if the
        rows are redundant). Raises :class:`SingularityError` when Jd loses rank or, with ``check``,
        when its condition number exceeds ``singular_cond``."""
        S = self._S0.copy()
        if self.nc == 0:
            return S, None
        Jd = Jc[:, self.idx_vd]
        if Jd.shape[0] == Jd.shape[1]:
            # LAPACK directly: half the cost of np.linalg.inv on these small matrices
            lu, piv, info = lapack.dgetrf(Jd)
            Jdi, info2 = lapack.dgetri(lu, piv)[:2] if info == 0 else (None, 1)
            if info or info2 or not np.all(np.isfinite(Jdi)) or (check and not (_cond1(Jd, Jdi) < self.singular_cond)):
                raise SingularityError(self._rank_message(Jd))
        else:
            Jdi = np.linalg.pinv(Jd)
        S[self.idx_vd] = -Jdi @ Jc[:, self.idx_va]
        return S, Jdi

    def _rank_message(self, Jd: np.ndarray) -> str:
        sv = np.linalg.svd(Jd, compute_uv=False)
        cond = sv[0] / max(sv[-1], 1e-300)
        return (
            f"singular configuration: the loop-closure Jacobian (dependent block, {Jd.shape[0]}x{Jd.shape[1]}) "
            f"loses rank (condition number {cond:.3g})"
        )

    def velocity_from_actuated(self, q: np.ndarray, va: np.ndarray) -> np.ndarray:
        """Full velocity v = S(q) va consistent with every loop."""
        return self.null_space(q) @ np.asarray(va, float)

    # ------------------------------------------------------------------------------- dynamics
    def reduced_terms(self, q: np.ndarray, v: np.ndarray, check: bool = True) -> ReducedTerms:
        """M, C, G, J in actuated coordinates at the state (q, v) (v should satisfy the loops).

        With ``check``, raises :class:`SingularityError` when the dependent constraint block or
        the reduced mass matrix is ill-conditioned (condition number above ``singular_cond``).
        """
        m, d = self.model, self.data
        pin.computeJointJacobiansTimeVariation(m, d, q, v)
        Jc, dJc = self._jacobians_from_data(True, v)
        S, Jdi = self._null_space_from(Jc, check)
        Sd = self._Sd0.copy()
        if self.nc:
            Sd[self.idx_vd] = -Jdi @ (dJc @ S)
        M = pin.crba(m, d, q)
        # pin 4 crba returns the full symmetric matrix
        Cf = pin.computeCoriolisMatrix(m, d, q, v)
        g = pin.computeGeneralizedGravity(m, d, q)
        Mr = S.T @ M @ S
        if check:
            ev = lapack.dsyevd(Mr, compute_v=0)[0]  # ascending eigenvalues of the symmetric M_r
            c = ev[-1] / ev[0] if ev[0] > 0 else np.inf
            if not c < self.singular_cond:
                raise SingularityError(
                    f"singular configuration: the reduced mass matrix is ill-conditioned (condition number {c:.3g})"
                )
        Cr = S.T @ (M @ Sd + Cf @ S)
        Gr = S.T @ g
        # task Jacobian
        Jf = pin.getFrameJacobian(m, d, self.task_frame_id, pin.LOCAL_WORLD_ALIGNED)
        dJf = pin.getFrameJacobianTimeVariation(m, d, self.task_frame_id, pin.LOCAL_WORLD_ALIGNED)
        if self.task_type == "position":
            return ReducedTerms(Mr, Cr, Gr, None, None, S, Sd, Jf[:3], dJf[:3])
        else:
            rpy = pin.rpy.matrixToRpy((d.oMi[self._task_joint] * self._task_local).rotation)
            E = pin.rpy.computeRpyJacobian(rpy, pin.LOCAL_WORLD_ALIGNED)
            Ei = np.linalg.inv(E)
            Jw = Jf[3:] @ S
            rpyd = Ei @ (Jw @ v[self.idx_va])
            Ed = pin.rpy.computeRpyJacobianTimeDerivative(rpy, rpyd, pin.LOCAL_WORLD_ALIGNED)
            Jt = np.vstack([Jf[:3] @ S, Ei @ Jw])
            Jwd = dJf[3:] @ S + Jf[3:] @ Sd
            Jtd = np.vstack([dJf[:3] @ S + Jf[:3] @ Sd, Ei @ (Jwd - Ed @ Ei @ Jw)])
        return ReducedTerms(Mr, Cr, Gr, Jt, Jtd, S, Sd)

    def full_tau(self, tau_a: np.ndarray) -> np.ndarray:
        """Generalized force (nv,) of actuator efforts tau_a on the actuated joints."""
        tau = np.zeros(self.nv)
        tau[self.idx_va] = tau_a
        return tau

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau_a: np.ndarray, tau_extra: np.ndarray | None = None) -> np.ndarray:
        """Full acceleration (nv,) through ``pin.constraintDynamics``, tau_a on the actuated joints."""
        tau = self.full_tau(tau_a)
        if tau_extra is not None:
            tau = tau + tau_extra
        if not self.constraint_models:
            return pin.aba(self.model, self.data, q, v, tau)
        return pin.constraintDynamics(self.model, self.data, q, v, tau, self.constraint_models, self.constraint_datas, self.prox)

    def reduced_forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau_a: np.ndarray) -> np.ndarray:
        """Full acceleration from the reduced terms: va' = M_r^-1 (tau_a - C_r va - G_r), v' = S va' + Sdot va."""
        t = self.reduced_terms(q, v, check=False)
        va = v[self.idx_va]
        dva = np.linalg.solve(t.M, tau_a - t.C @ va - t.G)
        return t.S @ dva + t.Sdot @ va

    def energy(self, q: np.ndarray, v: np.ndarray) -> tuple[float, float]:
        """(kinetic, gravitational potential) energy [J]."""
        m, d = self.model, self.data
        M = pin.crba(m, d, q)

        return 0.5 * float(v @ M @ v), float(pin.computePotentialEnergy(m, d, q))

    # ------------------------------------------------------------------------------- projection
    def _pin_residual_jacobian(self, q: np.ndarray):
        """Pinocchio's own residual and Jacobian of the loops (LOCAL frame 1): r = -c1Mc2 (translation,
        and log6 for welds), dr/dt = J v on the manifold. Cheaper than the world-frame pair."""
        m, d = self.model, self.data
        cms, cds = self.constraint_models, self.constraint_datas
        pin.computeJointJacobians(m, d, q)
        r = np.empty(self.nc)
        k = 0
        for i in range(len(cms)):
            cms[i].calc(m, d, cds[i])
            if self._is_weld[i]:
                r[k: k + 6] = -pin.log6(cds[i].c1Mc2).vector
                k += 6
            else:
                r[k: k + 3] = -cds[i].c1Mc2.translation
                k += 3
        return r, pin.getConstraintsJacobian(m, d, cms, cds)

    def project(self, q: np.ndarray, v: np.ndarray, tol: float = 1e-13, max_iter: int = 4):
        """Project (q, v) onto the constraint manifold: min-norm Newton on q, then v onto ker J_c.

        Returns (q, v, residual before the last Newton step) — after that step the residual is
        quadratically smaller (use :meth:`constraint_residual` to measure it).
        """
        if self.nc == 0:
            return q, v, 0.0
        m = self.model
        for it in range(max_iter):
            r, Jc = self._pin_residual_jacobian(q)
            nr = float(np.abs(r).max())
            # one Cholesky of J J^T serves the Newton step on q and the projection of v
            c, info = lapack.dpotrf(Jc @ Jc.T)
            if info:
                raise SingularityError(self._rank_message(Jc[:, self.idx_vd]))
            if nr < tol:
                x = lapack.dpotrs(c, Jc @ v)[0]
                return q, v - Jc.T @ x, nr
            x = lapack.dpotrs(c, np.stack([r, Jc @ v], axis=1))[0]
            q = pin.integrate(m, q, -Jc.T @ x[:, 0])
            if nr < 1e-8 or it == max_iter - 1:
                # one Newton step brings it to ~nr^2 (round-off); v onto ker J_c of this linearisation
                return q, v - Jc.T @ x[:, 1], nr
        return q, v, nr  # pragma: no cover

    def __repr__(self) -> str:
        return f"Robot('{self.name}', nq={self.nq}, nv={self.nv}, na={self.na}, loops={len(self.loops)})"


def load_robot(name_or_path: str | Path) -> Robot:
    """Load a robot: a URDF path, a bundled name ("p2us", "p2us_lumped", "stewart") or
    ``"example-robot-data:NAME"``."""
    return Robot(read_urdf(name_or_path))


@dataclass
class WorkspaceCheck:
    """Result of :meth:`Robot.workspace_check` for N task poses."""

    ok: np.ndarray  # (N,) bool
    qa: np.ndarray  # (N, na) actuated coordinates (NaN where unreachable)
    cond: np.ndarray  # (N,) condition number of dqa/dx (inf where unreachable)
    reason: list[str]  # "" where ok


def workspace_check(robot: Robot, X: np.ndarray, cond_max: float = 50.0, h: float = 1e-6) -> WorkspaceCheck:
    """Check task poses X (N, nx): reachable by every limb, actuated joints inside their limits,
    and away from singularities (condition number of the inverse Jacobian dqa/dx below cond_max).

    Uses the closed-form limb IK (vectorised; the inverse Jacobian by central differences).
    """
    lim = robot.limbs()
    if lim is None:
        from .errors import P2usError

        raise P2usError(
            f"workspace_check needs a closed-form limb IK and robot '{robot.name}' has none "
            "(recognised limbs: slider + rod, extensible leg); check poses one by one with full_inverse_kinematics"
        )
    X = np.atleast_2d(np.asarray(X, float))
    N = len(X)
    qa = lim.inverse_kinematics_batch(X)
    Ji = np.empty((N, robot.na, robot.nx))
    for k in range(robot.nx):
        dX = np.zeros(robot.nx)
        dX[k] = h
        Ji[:, :, k] = (lim.inverse_kinematics_batch(X + dX) - lim.inverse_kinematics_batch(X - dX)) / (2 * h)
    finite = np.all(np.isfinite(Ji), axis=(1, 2)) & np.all(np.isfinite(qa), axis=1)
    cond = np.full(N, np.inf)
    if finite.any():
        sv = np.linalg.svd(Ji[finite], compute_uv=False)
        cond[finite] = sv[:, 0] / np.maximum(sv[:, -1], 1e-300)
    inside = np.all((qa >= robot.qa_lower) & (qa <= robot.qa_upper), axis=1)
    ok = finite & inside & (cond < cond_max)
    reason = []
    for n in range(N):
        if ok[n]:
            reason.append("")
        elif not finite[n]:
            reason.append("unreachable")
        elif not inside[n]:
            reason.append("actuator limit")
        else:
            reason.append(f"near-singular (cond {cond[n]:.3g})")
    return WorkspaceCheck(ok, qa, cond, reason)
