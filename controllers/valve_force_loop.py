"""Inner force loop of a hydraulic leg: desired force -> servovalve command (Kim, Kang & Lee 2000, eq. 49-52).

Per leg, with the hydraulic force ``F = A1 P1 - A2 P2`` and the chamber equations of the plant
(``p2us_pin.families.stewart.hydraulics``)::

    F' = x_v g(sgn x_v, P) - beta (A1^2 / V1 + A2^2 / V2) y' - beta C_L (P1 - P2) (A1 / V1 + A2 / V2)
    g+ = beta K_q (A1 f(P_s - P1) / V1 + A2 f(P2 - P_r) / V2),   g- = beta K_q (A1 f(P1 - P_r) / V1 + A2 f(P_s - P2) / V2)

Asking for ``F' = F_d' - kappa (F - F_d)`` (first-order force error dynamics) gives the valve command::

    N = F_d' - kappa (F - F_d) + beta (A1^2 / V1 + A2^2 / V2) y' + beta C_L (P1 - P2) (A1 / V1 + A2 / V2)
    u = N / g(sgn N)

(the paper's eq. 52: the velocity term cancels the load-flow coupling, so the force loop does not
see the load's mass). ``F_d`` is the outer link-space controller's output; ``F_d'`` its rate, a
backward difference between control ticks through a first-order filter of time constant
``dfd_tau`` [s] (``dfd = 0`` drops the term). The command is not clipped here: the valve saturates
at |u| = 1 and the saturation time is measured on the logged command. The spool lag (tau_v) is not
compensated. The loop measures the chamber pressures and the leg velocity (``state.xa``,
``state.va``) and uses the nominal hydraulic parameters handed over by the family (``model``: A1,
A2, dead_volume, half_stroke, bulk_modulus, Kq, supply/return pressures, leakage,
transition_pressure).
"""

from __future__ import annotations

import numpy as np

from .base import Controller


class ValveForceLoop(Controller):
    """An outer effort controller closed through the hydraulic force loop (commands valves)."""

    commands = "valve"

    def __init__(self, outer: Controller, model: dict, kappa: float, dfd: bool = True, dfd_tau: float = 2e-3,
                 lead: float = 0.0):
        super().__init__()
        self.outer = outer
        self.name = f"{getattr(outer, 'name', 'controller')}+force_loop"
        self.consumes = getattr(outer, "consumes", "reduced")
        m = dict(model)
        self.A1, self.A2, self.Vd, self.h = (float(m[k]) for k in ("A1", "A2", "dead_volume", "half_stroke"))
        self.beta, self.Kq, self.Ps, self.Pr = (float(m[k]) for k in ("bulk_modulus", "Kq", "supply_pressure",
                                                                      "return_pressure"))
        self.CL, self.pt = float(m["leakage"]), float(m["transition_pressure"])
        if not kappa > 0:
            raise ValueError(f"force loop: kappa = {kappa!r} must be > 0 [1/s]")
        self.kappa, self.dfd, self.dfd_tau = float(kappa), bool(dfd), float(dfd_tau)
        if not lead >= 0:
            raise ValueError(f"force loop: lead = {lead!r} must be >= 0 [s]")
        self.lead = float(lead)
        self.reset()

    def reset(self) -> None:
        super().reset()
        if hasattr(self.outer, "reset"):
            self.outer.reset()
        self._fd_prev = None
        self._dfd = 0.0
        self._xv_prev = None
        self.Fd = None

    def _f(self, dp):
        return dp / np.sqrt(np.sqrt(dp * dp + self.pt * self.pt))

    def compute(self, t, dt, state, terms, ref):
        Fd = np.asarray(self.outer(t, state, terms, ref), float)
        self.Fd = Fd
        n = len(Fd)
        xa = state.xa
        P1, P2 = xa[n:2 * n], xa[2 * n:3 * n]
        y, yd = state.qa, state.va
        if self.dfd and self._fd_prev is not None and dt > 0:
            a = dt / (self.dfd_tau + dt)
            self._dfd = self._dfd + a * ((Fd - self._fd_prev) / dt - self._dfd)
        self._fd_prev = Fd
        A1, A2, beta = self.A1, self.A2, self.beta
        V1, V2 = self.Vd + A1 * (self.h + y), self.Vd + A2 * (self.h - y)
        F = A1 * P1 - A2 * P2
        N = (self._dfd if self.dfd else 0.0) - self.kappa * (F - Fd) + beta * (A1 * A1 / V1 + A2 * A2 / V2) * yd \
            + beta * self.CL * (P1 - P2) * (A1 / V1 + A2 / V2)
        f = self._f
        gp = beta * self.Kq * (A1 * f(self.Ps - P1) / V1 + A2 * f(P2 - self.Pr) / V2)
        gn = beta * self.Kq * (A1 * f(P1 - self.Pr) / V1 + A2 * f(self.Ps - P2) / V2)
        g = np.where(N >= 0, gp, gn)
        xv = N / np.maximum(g, 1e-12)
        u = xv
        if self.lead > 0 and self._xv_prev is not None and dt > 0:
            u = xv + self.lead * (xv - self._xv_prev) / dt
        self._xv_prev = xv
        return u

    def params(self) -> dict:
        out = dict(self.outer.params()) if hasattr(self.outer, "params") else {}
        out.update(force_loop={"kappa": self.kappa, "dfd": self.dfd, "dfd_tau": self.dfd_tau, "lead": self.lead})
        return out
