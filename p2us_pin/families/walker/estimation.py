"""What the walker's controller measures: noisy joint encoders, an IMU-like pitch, leg-kinematics base
estimation and a delay, computed on the controller's own (nominal) robot model.

Sensors (seeded Gaussian noise, ``numpy.random.default_rng(seed)``):

* joint encoders: q_j + N(0, ``encoder_rad``^2); joint rates by differences of successive readings,
  low-pass filtered (first order, time constant ``rate_filter_s``; 0 = raw differences);
* IMU: HAT pitch + N(0, ``imu_pitch_rad``^2) and pitch rate + N(0, ``gyro_rad_s``^2);
* base position and velocity (``base = "kinematic"``): the lowest contact point of the nominal model is
  on the ground and at rest — z_base puts it at height 0, (x_base', z_base') gives it zero velocity,
  x_base integrates x_base'. ``base = "true"`` passes the plant's base state through (an oracle);
* ``delay_ticks``: the controller acts on the estimate of that many ticks ago.

With zero noise, ``base = "true"`` and no delay the estimate equals the plant state (the plant steps
q+ = q + dt v+, so differences of exact encoder readings are the exact joint rates).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from .models import POINTS


@dataclass
class Sensing:
    """Sensor noise and estimation settings (see the module docstring); SI units."""

    encoder_rad: float = 0.0
    rate_filter_s: float = 0.0
    imu_pitch_rad: float = 0.0
    gyro_rad_s: float = 0.0
    base: str = "true"
    delay_ticks: int = 0
    seed: int = 0

    @property
    def ideal(self) -> bool:
        return (self.encoder_rad == 0 and self.imu_pitch_rad == 0 and self.gyro_rad_s == 0 and self.base == "true"
                and self.delay_ticks == 0)


class StateEstimator:
    """(q, v) estimates of the walker from its sensors (see the module docstring).

    ``robot``: the controller's nominal model (its contact points and Jacobians give the base
    estimate); the base is the first three coordinates (x, z, pitch), the joints the rest."""

    def __init__(self, robot, s: Sensing, dt: float):
        self.robot, self.s, self.dt = robot, s, dt
        self.rng = np.random.default_rng(s.seed)
        self.nb = 3
        self.prev_enc: np.ndarray | None = None
        self.rate: np.ndarray | None = None
        self.x_base: float | None = None
        self.queue: deque = deque()

    def measure(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The estimate the controller uses at this tick, from the plant's true (q, v)."""
        s, nb = self.s, self.nb
        enc = q[nb:] + (self.rng.normal(0.0, s.encoder_rad, q.size - nb) if s.encoder_rad else 0.0)
        if self.prev_enc is None:
            rate = v[nb:].copy()            # initialised at rest on the plan: the first rate is known
        else:
            rate = (enc - self.prev_enc) / self.dt
        if s.rate_filter_s > 0 and self.rate is not None:
            a = self.dt / (s.rate_filter_s + self.dt)
            rate = self.rate + a * (rate - self.rate)
        self.prev_enc, self.rate = enc, rate
        pitch = q[2] + (self.rng.normal(0.0, s.imu_pitch_rad) if s.imu_pitch_rad else 0.0)
        wy = v[2] + (self.rng.normal(0.0, s.gyro_rad_s) if s.gyro_rad_s else 0.0)
        qh, vh = q.copy(), v.copy()
        qh[nb:], vh[nb:], qh[2], vh[2] = enc, rate, pitch, wy
        if s.base == "kinematic":
            qh, vh = self._kinematic_base(qh, vh)
        self.queue.append((qh, vh))
        while len(self.queue) > s.delay_ticks + 1:
            self.queue.popleft()
        return self.queue[0]

    def _kinematic_base(self, qh, vh):
        q0 = qh.copy()
        q0[0] = q0[1] = 0.0
        terms = self.robot.full_terms(q0, np.zeros_like(vh), POINTS, drift=False, dynamics=False)
        k = int(np.argmin(terms.pk[:, 2]))
        name = POINTS[k]
        J = terms.Jk[terms.rows_of(name)]          # rows x, z; base columns 0, 1 are the identity
        vb = -(J[:, 2:] @ vh[2:])
        dt = self.dt
        self.x_base = qh[0] if self.x_base is None else self.x_base + dt * vb[0]
        qh, vh = qh.copy(), vh.copy()
        qh[0], qh[1] = self.x_base, -terms.pk[k, 2]
        vh[0], vh[1] = vb
        return qh, vh
