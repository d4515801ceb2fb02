"""Cubic Bezier approach path from the robot's pose to the reference's start, time-parameterised within
velocity and acceleration limits (Yoon et al. 2017, after Lepetic et al. 2003 and Jolly et al. 2009).

Control points (positions [m], headings [rad])::

    P0 = p(0),  P1 = P0 + d1 (cos th0, sin th0),  P2 = P3 - d2 (cos th3, sin th3),  P3 = p_r(0)
    B(u) = (1-u)^3 P0 + 3 (1-u)^2 u P1 + 3 (1-u) u^2 P2 + u^3 P3,   u in [0, 1]

so the path leaves the robot along its heading and reaches the reference's start along the
reference's heading. Speed profile along the arc length s (``n`` samples): the speed limit is
``v_lim(s) = min(v_max, sqrt(a_max / |kappa(s)|))`` (kappa the curvature), the tangential acceleration
is bounded by the friction circle ``a_t^2 + (v^2 kappa)^2 <= a_max^2``; a forward pass from ``v_start``
and a backward pass to ``v_end`` give the fastest profile within the limits (the end speed is lowered
if the limits do not allow it; :attr:`BezierApproach.v_end` is what was reached). Time follows from
``dt = 2 ds / (v_k + v_k+1)``. The yaw rate is ``w = kappa v``.
"""

from __future__ import annotations

import numpy as np

from .references import UnicycleTrajectory


def control_points(start_pose, goal_pose, d1: float, d2: float) -> np.ndarray:
    """(4, 2) control points P0..P3 (see the module docstring)."""
    x0, y0, th0 = start_pose
    x3, y3, th3 = goal_pose
    P0, P3 = np.array([x0, y0], float), np.array([x3, y3], float)
    return np.array([P0, P0 + d1 * np.array([np.cos(th0), np.sin(th0)]),
                     P3 - d2 * np.array([np.cos(th3), np.sin(th3)]), P3])


def bezier(P: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(B, B', B'') at parameters u (n,), each (n, 2)."""
    u = np.asarray(u, float)[:, None]
    a = 1.0 - u
    B = a ** 3 * P[0] + 3 * a ** 2 * u * P[1] + 3 * a * u ** 2 * P[2] + u ** 3 * P[3]
    d1 = 3 * a ** 2 * (P[1] - P[0]) + 6 * a * u * (P[2] - P[1]) + 3 * u ** 2 * (P[3] - P[2])
    d2 = 6 * a * (P[2] - 2 * P[1] + P[0]) + 6 * u * (P[3] - 2 * P[2] + P[1])
    return B, d1, d2


class BezierApproach(UnicycleTrajectory):
    """The approach path as a time-parameterised unicycle reference (see the module docstring)."""

    def __init__(self, start_pose, goal_pose, d1: float, d2: float, v_max: float, a_max: float,
                 v_start: float = 0.0, v_end: float | None = None, n: int = 4001):
        if not (v_max > 0 and a_max > 0):
            raise ValueError(f"Bezier approach: v_max and a_max must be positive, got {v_max}, {a_max}")
        self.P = control_points(start_pose, goal_pose, d1, d2)
        u = np.linspace(0.0, 1.0, n)
        B, dB, ddB = bezier(self.P, u)
        sp = np.linalg.norm(dB, axis=1)
        if np.any(sp < 1e-12):
            raise ValueError("Bezier approach: degenerate curve (zero tangent); the start and goal coincide")
        kap = (dB[:, 0] * ddB[:, 1] - dB[:, 1] * ddB[:, 0]) / sp ** 3
        s = np.concatenate([[0.0], np.cumsum(0.5 * (sp[1:] + sp[:-1]) * np.diff(u))])
        ds = np.diff(s)
        vlim = np.minimum(v_max, np.sqrt(a_max / np.maximum(np.abs(kap), 1e-12)))
        v = vlim.copy()
        v[0] = min(v_start, vlim[0])
        for k in range(n - 1):  # forward: accelerate within the friction circle
            at = np.sqrt(max(a_max ** 2 - (v[k] ** 2 * kap[k]) ** 2, 0.0))
            v[k + 1] = min(v[k + 1], np.sqrt(v[k] ** 2 + 2.0 * at * ds[k]))
        target = v[-1] if v_end is None else min(v_end, v[-1])
        v[-1] = target
        for k in range(n - 2, -1, -1):  # backward: brake within the friction circle
            at = np.sqrt(max(a_max ** 2 - (v[k + 1] ** 2 * kap[k + 1]) ** 2, 0.0))
            v[k] = min(v[k], np.sqrt(v[k + 1] ** 2 + 2.0 * at * ds[k]))
        vm = 0.5 * (v[1:] + v[:-1])
        if np.any(vm <= 0):
            raise ValueError("Bezier approach: the speed profile stalls (v_start = v_end = 0 at a sample)")
        self.t = np.concatenate([[0.0], np.cumsum(ds / vm)])
        self.s, self.v, self.kappa, self.B, self.heading = s, v, kap, B, np.unwrap(np.arctan2(dB[:, 1], dB[:, 0]))
        self.a_t = np.gradient(v, self.t)
        self.dkappa = np.gradient(kap, self.t)
        self.duration = float(self.t[-1])
        self.length = float(s[-1])
        self.v_end = float(v[-1])
        self.limits = {"v_max": float(v_max), "a_max": float(a_max), "v_start": float(v[0]), "v_end": float(v[-1]),
                       "d1": float(d1), "d2": float(d2), "length": self.length, "duration": self.duration}

    def accelerations(self) -> np.ndarray:
        """(n, 2): tangential and normal (v^2 kappa) acceleration along the profile [m/s^2]."""
        return np.stack([self.a_t, self.v ** 2 * self.kappa], axis=1)

    def state(self, t):
        t = min(max(float(t), 0.0), self.duration)
        k = int(np.clip(np.searchsorted(self.t, t) - 1, 0, len(self.t) - 2))
        f = (t - self.t[k]) / (self.t[k + 1] - self.t[k])
        lerp = lambda a: (1 - f) * a[k] + f * a[k + 1]  # noqa: E731
        p = np.array([lerp(self.B[:, 0]), lerp(self.B[:, 1]), lerp(self.heading)])
        v, kap = lerp(self.v), lerp(self.kappa)
        dv = lerp(self.a_t)
        return p, float(v), float(kap * v), float(dv), float(lerp(self.dkappa) * v + kap * dv)
