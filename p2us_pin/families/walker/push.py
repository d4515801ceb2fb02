"""Push recovery: the largest horizontal impulse on the HAT after which the walker keeps walking.

A push is a constant horizontal force ``impulse / duration`` on the HAT centre of mass, starting at the
``after``-th touchdown. Success: no fall, and the steps 2 to 6 after the push back within 10 % of the
planned step length. :func:`push_search` bisects the impulse in [0, max_impulse].
"""
from __future__ import annotations

import numpy as np

from .walk import WalkSettings, simulate_walk


def push_recovered(tr, plant_robot, ctrl_robot, s: WalkSettings, after: int, impulse: float, duration: float):
    """(recovered?, walk metrics) of one pushed walk (see the module docstring)."""
    n = after + 6
    ss = WalkSettings(**{**s.__dict__, "steps": n})
    r = simulate_walk(tr, plant_robot, ctrl_robot, ss, push=(after, impulse, duration))
    if r["fell"] or r["failure"] or r["steps"] < n:
        return False, r
    tail = np.array(r["step_lengths_m"])[after + 2:]
    return bool(len(tail) and np.all(np.abs(tail / r["planned_step_length_m"] - 1) < 0.10)), r


def push_search(tr, plant_robot, ctrl_robot, s: WalkSettings, after: int, duration: float, imax: float,
                iters: int) -> dict:
    """Bisection of the recovered forward impulse [N s] in [0, imax] with ``iters`` halvings."""
    lo, hi = 0.0, imax
    good, _ = push_recovered(tr, plant_robot, ctrl_robot, s, after, hi, duration)
    if good:
        return {"max_recovered_impulse_Ns": hi, "searched_up_to_Ns": imax, "duration_s": duration}
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        g, _ = push_recovered(tr, plant_robot, ctrl_robot, s, after, mid, duration)
        lo, hi = (mid, hi) if g else (lo, mid)
    return {"max_recovered_impulse_Ns": lo, "first_failed_Ns": hi, "duration_s": duration, "after_steps": after}
