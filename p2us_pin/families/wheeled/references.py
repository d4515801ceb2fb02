"""Reference motions of a unicycle: pose (x, y, theta) [m, m, rad], forward speed v_r [m/s], yaw rate w_r
[rad/s] and their time derivatives, as functions of time t [s].

Every reference is a :class:`UnicycleTrajectory` with ``state(t) -> (pose (3,), v, w, dv, dw)``:

* :class:`Line` — constant speed along a heading from a start point;
* :class:`Circle` — constant speed on a circle (counter-clockwise for speed > 0), from a start angle;
* :class:`Lissajous` — ``x = x0 + Ax sin(t / a)``, ``y = y0 + Ay sin(t / b)`` (a figure-eight when
  ``a = 2 b``); heading and rates from the curve's derivatives (v_r = |p'|, w_r = (x'y'' - y'x'')/v_r^2);
* :class:`SpeedProfile` — given v_r(t) = v1 + (v0 - v1) exp(-k t) and w_r(t) = W sin(omega t) from a
  start pose: the unicycle equations x' = v cos(theta), y' = v sin(theta), theta' = w integrated once
  on a fine grid (RK4 at ``grid_dt``; the rates themselves are exact, the pose is a cubic Hermite
  interpolation of the grid with its exact derivatives, error ~ (grid_dt)^4);
* :class:`Delayed` — a path segment (e.g. the Bezier approach) for t < T, then another reference
  delayed by T.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class UnicycleTrajectory:
    """Base class: ``state(t) -> (pose, v, w, dv, dw)``; ``duration`` the natural end (inf if none)."""

    duration: float = float("inf")

    def state(self, t: float):  # pragma: no cover - interface
        raise NotImplementedError

    def pose(self, t: float) -> np.ndarray:
        return self.state(t)[0]

    def sample(self, ts) -> np.ndarray:
        """(n, 5): x, y, theta, v, w at the times ts."""
        out = []
        for t in ts:
            p, v, w, _, _ = self.state(float(t))
            out.append([p[0], p[1], p[2], v, w])
        return np.array(out)


@dataclass
class Line(UnicycleTrajectory):
    start: tuple
    heading: float
    speed: float

    def state(self, t):
        c, s = np.cos(self.heading), np.sin(self.heading)
        p = np.array([self.start[0] + self.speed * t * c, self.start[1] + self.speed * t * s, self.heading])
        return p, self.speed, 0.0, 0.0, 0.0


@dataclass
class Circle(UnicycleTrajectory):
    center: tuple
    radius: float
    start_angle: float
    speed: float

    def state(self, t):
        w = self.speed / self.radius
        phi = self.start_angle + w * t
        p = np.array([self.center[0] + self.radius * np.cos(phi), self.center[1] + self.radius * np.sin(phi),
                      phi + np.pi / 2.0])
        return p, self.speed, w, 0.0, 0.0


@dataclass
class Lissajous(UnicycleTrajectory):
    """x = x0 + Ax sin(t/a), y = y0 + Ay sin(t/b); heading continuous (unwrapped along t)."""

    amplitude: tuple
    periods: tuple  # (a, b) [s]
    center: tuple = (0.0, 0.0)

    def _derivs(self, t):
        (Ax, Ay), (a, b) = self.amplitude, self.periods
        x = (self.center[0] + Ax * np.sin(t / a), Ax / a * np.cos(t / a), -Ax / a ** 2 * np.sin(t / a),
             -Ax / a ** 3 * np.cos(t / a))
        y = (self.center[1] + Ay * np.sin(t / b), Ay / b * np.cos(t / b), -Ay / b ** 2 * np.sin(t / b),
             -Ay / b ** 3 * np.cos(t / b))
        return x, y

    def state(self, t):
        (x, xd, xdd, xddd), (y, yd, ydd, yddd) = self._derivs(t)
        v2 = xd * xd + yd * yd
        v = np.sqrt(v2)
        w = (xd * ydd - yd * xdd) / v2
        dv = (xd * xdd + yd * ydd) / v
        num, dnum = xd * ydd - yd * xdd, xd * yddd - yd * xddd
        dw = dnum / v2 - num * 2.0 * (xd * xdd + yd * ydd) / v2 ** 2
        th = np.arctan2(yd, xd)
        return np.array([x, y, th]), float(v), float(w), float(dv), float(dw)


class SpeedProfile(UnicycleTrajectory):
    """v_r = v1 + (v0 - v1) exp(-k t), w_r = W sin(omega t) from ``start`` (see the module docstring)."""

    def __init__(self, start, v0: float, v1: float, k: float, W: float, omega: float, horizon: float,
                 grid_dt: float = 1e-3):
        self.start = tuple(float(s) for s in start)
        self.v0, self.v1, self.k, self.W, self.omega = float(v0), float(v1), float(k), float(W), float(omega)
        self.duration = float(horizon)
        n = int(np.ceil(horizon / grid_dt)) + 1
        self._h = float(horizon) / (n - 1)
        ts = np.arange(n) * self._h
        X = np.empty((n, 3))
        X[0] = self.start
        f = lambda t, s: np.array([self.v(t) * np.cos(s[2]), self.v(t) * np.sin(s[2]), self.w(t)])  # noqa: E731
        for i in range(n - 1):
            t, s, h = ts[i], X[i], self._h
            k1 = f(t, s)
            k2 = f(t + h / 2, s + h / 2 * k1)
            k3 = f(t + h / 2, s + h / 2 * k2)
            k4 = f(t + h, s + h * k3)
            X[i + 1] = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self._X = X
        vt, wt = self.v(ts), self.w(ts)
        self._D = np.stack([vt * np.cos(X[:, 2]), vt * np.sin(X[:, 2]), wt], axis=1) * self._h  # h dX/dt

    def v(self, t):
        return self.v1 + (self.v0 - self.v1) * np.exp(-self.k * t)

    def w(self, t):
        return self.W * np.sin(self.omega * t)

    def state(self, t):
        t = min(max(float(t), 0.0), self.duration)
        i = min(int(t / self._h), len(self._X) - 2)
        s = (t - i * self._h) / self._h
        s2, s3 = s * s, s * s * s
        h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
        p = h00 * self._X[i] + h10 * self._D[i] + h01 * self._X[i + 1] + h11 * self._D[i + 1]
        ex = math.exp(-self.k * t)
        v = self.v1 + (self.v0 - self.v1) * ex
        return p, v, self.W * math.sin(self.omega * t), -self.k * (self.v0 - self.v1) * ex, \
            self.W * self.omega * math.cos(self.omega * t)


    def sample(self, ts) -> np.ndarray:
        """(n, 5): x, y, theta, v, w at the times ts (vectorised Hermite interpolation)."""
        t = np.clip(np.asarray(ts, float), 0.0, self.duration)
        i = np.minimum((t / self._h).astype(int), len(self._X) - 2)
        s = ((t - i * self._h) / self._h)[:, None]
        s2, s3 = s * s, s * s * s
        p = ((2 * s3 - 3 * s2 + 1) * self._X[i] + (s3 - 2 * s2 + s) * self._D[i] + (-2 * s3 + 3 * s2) * self._X[i + 1]
             + (s3 - s2) * self._D[i + 1])
        return np.column_stack([p, self.v(t), self.w(t)])


class Delayed(UnicycleTrajectory):
    """``first`` for t < T (``first.duration``), then ``then`` at t - T."""

    def __init__(self, first: UnicycleTrajectory, then: UnicycleTrajectory):
        self.first, self.then = first, then
        self.T = float(first.duration)
        self.duration = self.T + then.duration

    def state(self, t):
        return self.first.state(t) if t < self.T else self.then.state(t - self.T)

    def sample(self, ts) -> np.ndarray:
        ts = np.asarray(ts, float)
        early = ts < self.T
        out = np.empty((len(ts), 5))
        if early.any():
            out[early] = self.first.sample(ts[early])
        if (~early).any():
            out[~early] = self.then.sample(ts[~early] - self.T)
        return out
