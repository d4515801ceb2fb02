"""Pinocchio models of the planar bipeds and the numerical dynamics built strictly on them.

* ``kelly5.urdf``: fixed-base chain rooted at the stance foot (see the URDF header).
  :func:`kelly5_floating_model` adds a planar translation (prismatic x, z) under the stance foot, which is
  what the heel-strike impact needs (at impact the old stance foot may leave the ground).
* ``walker.urdf``: planar floating base (prismatic x, prismatic z, revolute pitch) carrying the HAT.

All numbers (M, h, Jacobians, dJ v, impacts) come from Pinocchio: ``crba``, ``nonLinearEffects``,
``computeFrameJacobian``, ``getFrameClassicalAcceleration``; the impact map is the plastic impulse of the
constrained KKT system ``[M -J^T; J 0] [v+; L] = [M v-; 0]``.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from ...core.urdf_io import bundled_dir

URDF_DIR = bundled_dir()
KELLY5_URDF = URDF_DIR / "kelly5.urdf"
WALKER_URDF = URDF_DIR / "walker.urdf"

# Pinocchio's frame conventions used throughout: world-aligned linear parts, rows (x, z) of the plane.
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
PLANE_ROWS = [0, 2]


def load_model(path: str | Path) -> pin.Model:
    """The Pinocchio model of a walker URDF, read through the project's one URDF entry point."""
    from ...core.urdf_io import read_urdf

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"urdf: file not found: {path}")
    return read_urdf(path).model


@lru_cache(maxsize=None)
def kelly5_model() -> pin.Model:
    return load_model(KELLY5_URDF)


@lru_cache(maxsize=None)
def walker_model() -> pin.Model:
    return load_model(WALKER_URDF)


def _with_planar_translation(urdf_text: str, root_link: str) -> str:
    """Insert world -> prismatic x -> prismatic z -> ``root_link`` above the root of a URDF."""
    tree = ET.fromstring(urdf_text)
    for name, parent, child, axis in (("base_px", "world", "base_px_link", "1 0 0"),
                                      ("base_pz", "base_px_link", root_link, "0 0 1")):
        j = ET.SubElement(tree, "joint", name=name, type="prismatic")
        ET.SubElement(j, "parent", link=parent)
        ET.SubElement(j, "child", link=child)
        ET.SubElement(j, "origin", xyz="0 0 0", rpy="0 0 0")
        ET.SubElement(j, "axis", xyz=axis)
        ET.SubElement(j, "limit", lower="-100", upper="100", effort="0", velocity="100")
    ET.SubElement(tree, "link", name="world")
    ET.SubElement(tree, "link", name="base_px_link")
    return ET.tostring(tree, encoding="unicode")


@lru_cache(maxsize=None)
def kelly5_floating_model() -> pin.Model:
    """Kelly's biped with the stance foot free to translate: q = [x, z, q_kelly5(5)]."""
    txt = _with_planar_translation(KELLY5_URDF.read_text(), "ground")
    return pin.buildModelFromXML(txt)


def kelly5_relabel() -> np.ndarray:
    """Linear left/right relabel of Kelly5 relative angles (q and v alike).

    Absolute link angles phi_i = sum_{j<=i} q_j.  Because stance-leg links point along +z of their frames and
    swing-leg links along -z, swapping the legs maps (phi1..phi5) -> (phi5, phi4, phi3, phi2, phi1).
    """
    S = np.tril(np.ones((5, 5)))           # phi = S q
    P = np.eye(5)[::-1]
    return np.linalg.solve(S, P @ S)


def walker_relabel(model: pin.Model | None = None) -> np.ndarray:
    """Permutation swapping the left and right legs of walker.urdf (base coordinates unchanged)."""
    model = model or walker_model()
    n = model.nv
    P = np.zeros((n, n))
    for j in range(1, model.njoints):
        name = model.names[j]
        other = name.replace("_l", "_R").replace("_r", "_l").replace("_R", "_r") if name[-2:] in ("_l", "_r") else name
        jo = model.getJointId(other)
        P[model.joints[jo].idx_v, model.joints[j].idx_v] = 1.0
    return P


def joint_index(model: pin.Model, name: str) -> int:
    jid = model.getJointId(name)
    if jid >= model.njoints:
        raise ValueError(f"model: no joint named {name!r}")
    return model.joints[jid].idx_v


_FID_CACHE: dict = {}


def frame_id(model: pin.Model, name: str) -> int:
    key = (id(model), name)
    fid = _FID_CACHE.get(key)
    if fid is not None:
        return fid
    fid = model.getFrameId(name)
    if fid >= len(model.frames):
        raise ValueError(f"model: no frame named {name!r}")
    _FID_CACHE[key] = fid
    return fid


class PinDynamics:
    """Numerical planar dynamics from a Pinocchio model; contact points are frames, 2 rows (x, z) each."""

    def __init__(self, model: pin.Model):
        self.model = model
        self.data = model.createData()
        self._il = np.tril_indices(model.nv, -1)

    def _sym(self, M):
        M = M.copy()
        M[self._il] = M.T[self._il]
        return M

    def mass(self, q):
        return self._sym(pin.crba(self.model, self.data, q))

    def mass_inv(self, q):
        return self._sym(pin.computeMinverse(self.model, self.data, q))

    def nle(self, q, v):
        return pin.nonLinearEffects(self.model, self.data, q, v).copy()

    def kinematics(self, q, v=None):
        v = np.zeros(self.model.nv) if v is None else v
        pin.forwardKinematics(self.model, self.data, q, v, np.zeros(self.model.nv))
        pin.updateFramePlacements(self.model, self.data)
        pin.computeJointJacobians(self.model, self.data, q)

    def frame_pos(self, name):
        """After :meth:`kinematics`: (x, z) of a frame."""
        return self.data.oMf[frame_id(self.model, name)].translation[PLANE_ROWS].copy()

    def frame_pitch(self, name):
        R = self.data.oMf[frame_id(self.model, name)].rotation
        return float(np.arctan2(R[0, 2], R[2, 2]))

    def frame_jac(self, name, rows=("x", "z")):
        """After :meth:`kinematics`: rows of the world-aligned Jacobian ('x', 'z', 'pitch')."""
        J = pin.getFrameJacobian(self.model, self.data, frame_id(self.model, name), LWA)
        idx = {"x": 0, "z": 2, "pitch": 4}
        return J[[idx[r] for r in rows]].copy()

    def frame_dJv(self, name, rows=("x", "z")):
        """After :meth:`kinematics` with v: classical acceleration drift dJ/dt v of the frame."""
        acc = pin.getFrameClassicalAcceleration(self.model, self.data, frame_id(self.model, name), LWA)
        full = np.concatenate([acc.linear, acc.angular])
        idx = {"x": 0, "z": 2, "pitch": 4}
        return full[[idx[r] for r in rows]].copy()

    def contact_jac(self, q, v, contacts):
        """Stacked (x, z) Jacobians and drifts of the contact frames (list of names or (name, rows))."""
        self.kinematics(q, v)
        Js, ds = [], []
        for c in contacts:
            name, rows = (c, ("x", "z")) if isinstance(c, str) else c
            Js.append(self.frame_jac(name, rows))
            ds.append(self.frame_dJv(name, rows))
        if not Js:
            return np.zeros((0, self.model.nv)), np.zeros(0)
        return np.vstack(Js), np.concatenate(ds)

    def forward(self, q, v, tau, contacts=()):
        """Constrained forward dynamics: M a + h = tau + J^T lam, J a + dJ v = 0 (KKT solve)."""
        M = self.mass(q)
        h = self.nle(q, v)
        J, d = self.contact_jac(q, v, contacts)
        nc = J.shape[0]
        if nc == 0:
            return np.linalg.solve(M, tau - h), np.zeros(0)
        K = np.block([[M, -J.T], [J, np.zeros((nc, nc))]])
        sol = np.linalg.solve(K, np.concatenate([tau - h, -d]))
        return sol[: M.shape[0]], sol[M.shape[0]:]

    def impact(self, q, v_minus, contacts):
        """Plastic impact: [M -J^T; J 0][v+; L] = [M v-; 0].  Returns (v+, impulse L)."""
        M = self.mass(q)
        J, _ = self.contact_jac(q, v_minus, contacts)
        nc = J.shape[0]
        K = np.block([[M, -J.T], [J, np.zeros((nc, nc))]])
        sol = np.linalg.solve(K, np.concatenate([M @ v_minus, np.zeros(nc)]))
        return sol[: M.shape[0]], sol[M.shape[0]:]
