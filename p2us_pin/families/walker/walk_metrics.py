"""Metrics of a closed-loop walk, accumulated tick by tick from what the plant resolved.

:class:`WalkRecorder` is fed once per plant step with the time, the state after the step and the
plant's :class:`~p2us_pin.core.contact_plant.ContactStep` (contact forces, positions at the start of the
step), and gives, at the end:

* ``steps``: touchdowns, counted when a foot starts carrying force (f_z > 1 N on heel or toe) after more
  than 50 ms in the air, and only alternately (r, l, r, ...);
* ``step_lengths_m``: x distance between successive touchdown heels, ``mean_step_length_m`` and
  ``planned_step_length_m``; ``step_length_error_rel`` = |mean / planned - 1|;
* ``max_slip_per_step_m``: per stance, the path length along x of the foot's contact points while they
  carry force (f_z > 1 N), summed over heel and toe (conservative);
* ``friction_cone_violations``: (point, tick) pairs with |f_x| > mu f_z (1e-6 relative and absolute slack);
* ``fell``: hip below 0.55 m, |HAT pitch| > 0.8 rad or a non-finite state (the walk stops there).
"""

from __future__ import annotations

import numpy as np

from .models import FEET, POINTS

#: a contact point carries force above this normal force [N]
LOADED_N = 1.0
#: a foot must have been airborne this long [s] for a new touchdown
AIRBORNE_S = 0.05


def fell(q: np.ndarray) -> bool:
    """The fall test: hip below 0.55 m, |pitch| > 0.8 rad, or a non-finite state."""
    return bool(q[1] < 0.55 or abs(q[2]) > 0.8 or not np.all(np.isfinite(q)))


class WalkRecorder:
    """Accumulates the walk's events and metrics (see the module docstring)."""

    def __init__(self, mu: float):
        self.mu = mu
        self.touchdowns: list[tuple[float, str, float]] = []   # (t, foot, heel x)
        self.in_contact = {p: False for p in POINTS}
        self.airborne_since = {"r": None, "l": 0.0}
        self.prev_x: dict = {}
        self.step_slips: list[float] = []
        self.foot_slip = {"r": 0.0, "l": 0.0}
        self.cone_viol = 0

    @property
    def n_steps(self) -> int:
        return len(self.touchdowns)

    def update(self, t: float, step) -> None:
        forces, pos = step.forces, step.positions
        for f in forces.values():
            if f[1] > 1e-6 and abs(f[0]) > self.mu * f[1] * (1 + 1e-6) + 1e-6:
                self.cone_viol += 1
        for foot, pts in FEET.items():
            on = any(forces[p][1] > LOADED_N for p in pts)
            was = any(self.in_contact[p] for p in pts)
            if on and not was:
                last_foot = self.touchdowns[-1][1] if self.touchdowns else "r"
                since = self.airborne_since[foot]
                if since is not None and t - since > AIRBORNE_S and foot != last_foot:
                    self.touchdowns.append((t, foot, float(pos[pts[0]][0])))
                    self.step_slips.append(self.foot_slip[foot])
                    self.foot_slip[foot] = 0.0
                self.airborne_since[foot] = None
            if not on and was:
                self.airborne_since[foot] = t
        for p in POINTS:
            x = float(pos[p][0])
            on = forces[p][1] > LOADED_N
            if on and self.in_contact[p] and p in self.prev_x:
                self.foot_slip[p[-1]] = max(self.foot_slip[p[-1]], 0.0) + abs(x - self.prev_x[p])
            self.prev_x[p] = x
            self.in_contact[p] = on

    def metrics(self, planned_L: float) -> dict:
        slips = self.step_slips[1:] + [max(self.foot_slip.values())]
        xs = [x for _, _, x in self.touchdowns]
        L = np.diff(xs) if len(xs) > 1 else np.array([])
        res = {
            "steps": len(self.touchdowns),
            "max_slip_per_step_m": float(max(slips)) if slips else 0.0,
            "friction_cone_violations": int(self.cone_viol),
            "mean_step_length_m": float(np.mean(L)) if len(L) else 0.0,
            "planned_step_length_m": float(planned_L),
            "step_lengths_m": L.tolist(),
        }
        if planned_L > 0 and res["mean_step_length_m"] > 0:
            res["step_length_error_rel"] = abs(res["mean_step_length_m"] / planned_L - 1)
        return res
