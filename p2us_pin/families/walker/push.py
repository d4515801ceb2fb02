"""Push recovery: the largest horizontal impulse on the HAT after which the walker keeps walking.

A push (:class:`~p2us_pin.families.walker.walk.Push`) is a constant horizontal force impulse / duration
on the HAT centre of mass, starting at a gait phase (a fraction of the step time after a heel strike)
of the step that follows the ``after``-th touchdown; a negative impulse pushes backward.

Success (:func:`push_recovered`): no fall, no solver failure, and the walker is back on the plan within
two steps: counting the step the push hits as the first, steps 3, 4 and 5 after the push are each
within 10 % of the planned step length. :func:`push_bisection` finds the largest recovered impulse in
[0, max] by bisection to a given resolution (the walks of a bisection depend on each other, so one
bisection is one run of a study).
"""
from __future__ import annotations

import numpy as np

from .walk import Push, WalkSettings, simulate_walk

#: steps after the push allowed to recover, and steps that must then be within RECOVERY_BAND of the plan
RECOVERY_STEPS, HELD_STEPS, RECOVERY_BAND = 2, 3, 0.10


def push_recovered(tr, plant_robot, ctrl_robot, s: WalkSettings, push: Push) -> tuple[bool, dict]:
    """(recovered?, walk metrics) of one pushed walk (see the module docstring)."""
    ss = WalkSettings(**{**s.__dict__, "steps": push.after + 1})
    r = simulate_walk(tr, plant_robot, ctrl_robot, ss, push=push)
    k = r.get("push_step")
    if r["fell"] or r["failure"] or k is None:
        return False, r
    L = np.array(r["step_lengths_m"])
    first = k - 1 + RECOVERY_STEPS          # index in L of the first step that must be back on the plan
    tail = L[first:first + HELD_STEPS]
    ok = len(tail) == HELD_STEPS and bool(np.all(np.abs(tail / r["planned_step_length_m"] - 1) < RECOVERY_BAND))
    return ok, r


def push_bisection(tr, plant_robot, ctrl_robot, s: WalkSettings, after: int, phase: float, direction: str,
                   duration: float, imax: float, resolution: float) -> dict:
    """Largest recovered impulse magnitude [N s] in [0, imax] at one phase and direction, to
    ``resolution``: ``max_recovered_Ns`` (``imax`` when even that is recovered: a lower bound),
    ``first_failed_Ns`` and why that walk failed, the number of walks."""
    sign = 1.0 if direction == "forward" else -1.0

    def ok(imp):
        good, r = push_recovered(tr, plant_robot, ctrl_robot, s, Push(after, sign * imp, duration, phase))
        why = [] if good else (r.get("checks_failed") or ["not back on the plan"])
        if not good and not r["fell"] and not r["failure"]:
            L = np.round(np.array(r["step_lengths_m"])[max(0, (r.get("push_step") or 1) - 1):], 3).tolist()
            why = [f"steps after the push {L}"] + [w for w in why if not w.startswith("stopped")]
        return good, why

    walks = 1
    good, why = ok(imax)
    out = {"phase": phase, "direction": direction, "duration_s": duration, "resolution_Ns": resolution}
    if good:
        return {**out, "max_recovered_Ns": imax, "first_failed_Ns": None, "lower_bound": True, "walks": walks}
    lo, hi, why_hi = 0.0, imax, why
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        g, w = ok(mid)
        walks += 1
        if g:
            lo = mid
        else:
            hi, why_hi = mid, w
    return {**out, "max_recovered_Ns": lo, "first_failed_Ns": hi, "lower_bound": False, "walks": walks,
            "first_failed_why": why_hi[:2]}


def push_search(tr, plant_robot, ctrl_robot, s: WalkSettings, after: int, duration: float, imax: float,
                iters: int) -> dict:
    """``[push]``: the forward push at the ``after``-th heel strike, bisected with ``iters`` halvings."""
    r = push_bisection(tr, plant_robot, ctrl_robot, s, after, 0.0, "forward", duration, imax, imax / 2 ** iters)
    out = {"max_recovered_impulse_Ns": r["max_recovered_Ns"], "duration_s": duration, "after_steps": after}
    if r["lower_bound"]:
        out["searched_up_to_Ns"] = imax
    else:
        out["first_failed_Ns"] = r["first_failed_Ns"]
    return out
