"""A user's own controller, named in configs as ``class = "user_controllers:ComputedTorque"`` (the
tests folder is on the Python path; a config's own folder is searched first)."""

from __future__ import annotations

import numpy as np

from p2us_pin.controllers.base import Controller


class ComputedTorque(Controller):
    """tau = M (aa_ref - 2 zeta wn de - wn^2 e) + C va + G: the error dynamics of every joint are
    e'' + 2 zeta wn e' + wn^2 e = 0 on an exact model, whatever the robot's inertias."""

    name = "user-CT"
    GAINS = {"wn": 20.0, "zeta": 1.0}

    def __init__(self, gains: dict | None, na: int):
        super().__init__()
        unknown = set(gains or {}) - set(self.GAINS)
        if unknown:
            raise ValueError(f"unknown gain {sorted(unknown)[0]} (gains: wn, zeta)")
        self.gains = {**self.GAINS, **(gains or {})}
        self.na = na

    def compute(self, t, dt, state, terms, ref):
        wn, z = float(self.gains["wn"]), float(self.gains["zeta"])
        e, de = state.qa - ref.qa, state.va - ref.va
        a = ref.aa - 2.0 * z * wn * de - wn * wn * e
        return terms.M @ a + terms.C @ state.va + terms.G

    def params(self) -> dict:
        return dict(self.gains)
