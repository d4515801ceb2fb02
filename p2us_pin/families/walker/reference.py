"""The optimised gait as a reference to walk: one planned step played by phase time, relabelled every step.

The plan is one right-stance step (domains ``flat`` -> ``toe`` -> ``double``, knots and Hermite-Simpson
midpoints). At phase time tau in [0, T) of step k: q by cubic Hermite interpolation through the plan's
(q, v) samples, v, a, u and the contact forces f linearly; odd steps are the left-stance mirror (legs
swapped by the relabel P, torques by the actuator swap, contact names _r <-> _l). The planned contact
set of each domain is :data:`PLANNED` (right stance). The base x of the plan is relative to the
step's start (the stance heel at x = 0 at the start of the step).
"""

from __future__ import annotations

import numpy as np

from .models import actuator_swap, swap_side, walker_relabel

#: planned contacts of each domain of a right-stance step
PLANNED = {"flat": ("heel_r", "toe_r"), "toe": ("toe_r",), "double": ("toe_r", "heel_l")}


class GaitReference:
    """Plan of one step (right stance) as functions of the phase time; left steps by relabel."""

    def __init__(self, tr: list[dict], robot):
        self.doms = []
        for d in tr:
            o = np.argsort(d["t"], kind="stable")
            dd = {k: d[k][..., o] if isinstance(d[k], np.ndarray) and d[k].ndim >= 1 and d[k].shape[-1] == len(o)
                  else d[k] for k in ("t", "q", "v", "a", "u")}
            dd["f"] = {fr: f[:, o] for fr, f in d["f"].items()}
            dd["name"] = d["name"]
            dd["t0"], dd["t1"] = float(dd["t"][0]), float(dd["t"][-1])
            dd["frames"] = list(dd["f"])
            dd["X"] = np.vstack([dd["v"], dd["a"], dd["u"]] + [dd["f"][fr] for fr in dd["frames"]])
            self.doms.append(dd)
        #: step time [s] and planned step length [m] (x of the base over one step)
        self.T = self.doms[-1]["t1"]
        self.L = float(tr[-1]["q"][0, -1] - tr[0]["q"][0, 0])
        self.bounds = [d["t0"] for d in self.doms] + [self.T]
        self.P = walker_relabel(robot)
        self.u_swap = actuator_swap(robot)

    def domain(self, tau: float) -> int:
        for i, d in enumerate(self.doms):
            if tau < d["t1"] or i == len(self.doms) - 1:
                return i
        return len(self.doms) - 1

    def planned(self, tau: float, left: bool) -> tuple:
        """Planned contact names at phase time tau."""
        names = PLANNED[self.doms[self.domain(tau)]["name"]]
        return tuple(swap_side(p) for p in names) if left else names

    def at(self, tau: float, left: bool):
        """(domain index, q, v, a, u, f) at phase time tau of a right (``left`` False) or left step."""
        i = self.domain(tau)
        d = self.doms[i]
        X = d["X"]
        tau = min(max(tau, d["t0"]), d["t1"])
        t = d["t"]
        k = min(max(int(np.searchsorted(t, tau, side="right")) - 1, 0), len(t) - 2)
        h = t[k + 1] - t[k]
        s = (tau - t[k]) / h if h > 0 else 0.0
        # cubic Hermite for q (with v), linear for v, a, u, f
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        q = h00 * d["q"][:, k] + h10 * h * d["v"][:, k] + h01 * d["q"][:, k + 1] + h11 * h * d["v"][:, k + 1]
        x = (1 - s) * X[:, k] + s * X[:, k + 1]
        nv = q.shape[0]
        nu = len(self.u_swap)
        v, a, u = x[:nv], x[nv:2 * nv], x[2 * nv:2 * nv + nu]
        f = {fr: x[2 * nv + nu + 2 * j:2 * nv + nu + 2 + 2 * j] for j, fr in enumerate(d["frames"])}
        if left:
            q, v, a, u = self.P @ q, self.P @ v, self.P @ a, u[self.u_swap]
            f = {swap_side(fr): val for fr, val in f.items()}
        return i, q, v, a, u, f
