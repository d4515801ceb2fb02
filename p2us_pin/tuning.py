"""Gain tuning by Harmony Search on the paper's cost (eq. 52): Obj = ITAE + w_u mean|dF/dt|.

Each harmony is a set of gains (the names in ``bounds``; the others from ``fixed`` or the
controller defaults); each evaluation is one closed-loop simulation with
:func:`p2us_pin.study.run_comparison`. ITAE [m s] on the Euclidean task error and mean|dF/dt| [N/s]
have different units: the paper adds them unweighted; ``du_weight`` (default 1e-4 s^2 m/N,
an ASSUMPTION documented in docs/p2us.md) sets their balance. Gains the controller rejects (e.g.
ABS's stability condition) and diverged runs cost ``PENALTY``.

Gains named in ``log_scale`` are searched as log10(gain) in [log10 lo, log10 hi] (bounds must be
> 0): the harmony memory, the random draws and the pitch bandwidth then act on decades, which
suits gains whose plausible range spans several orders of magnitude (e.g. ABS's zeta).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .harmony import harmony_search
from .study import run_comparison

PENALTY = 1e6


@dataclass
class TuningResult:
    gains: dict  # best gains (tuned and fixed)
    objective: float
    itae: float
    mean_dforce: float
    history: np.ndarray
    evaluations: int
    seed: int
    wall_s: float
    log_scale: tuple = ()  # gains searched in log10
    evaluated: list = None  # [(gains dict, objective)] of every evaluation, in order


def tuning_objective(metrics: dict, du_weight: float) -> float:
    """ITAE + du_weight * mean|dF/dt| (eq. 52)."""
    return float(metrics["itae"] + du_weight * metrics["mean_dforce"])


def tune_gains(controller: str, nominal, plant, reference_fn, disturbance, bounds: dict, *,
               fixed: dict | None = None, sim: dict | None = None, hsa: dict | None = None, seed: int = 0,
               du_weight: float = 1e-4, log_scale=(), init=None) -> TuningResult:
    """Harmony-Search the gains of ``controller`` (registry name) inside ``bounds`` {gain: (lo, hi)}.

    ``log_scale``: names of gains searched in log10 (see the module doc); ``hsa`` bandwidths are
    then in decades for those gains. ``init``: optional list of gain dicts placed first in the
    initial harmony memory (missing names: the box centre), e.g. published gains to start from.
    """
    from controllers.registry import make_controller

    names = list(bounds)
    if not names:
        raise ValueError("tune_gains: give at least one gain to tune in bounds")
    logs = tuple(log_scale or ())
    bad = [k for k in logs if k not in bounds]
    if bad:
        raise ValueError(f"tune_gains: log_scale names {bad} are not in bounds ({names})")
    is_log = np.array([k in logs for k in names])
    lo = np.array([float(bounds[k][0]) for k in names])
    hi = np.array([float(bounds[k][1]) for k in names])
    if np.any(lo[is_log] <= 0):
        raise ValueError(f"tune_gains: log-scale gains need bounds > 0 (got {[(k, bounds[k]) for k in logs]})")
    lo = np.where(is_log, np.log10(np.where(is_log, lo, 1.0)), lo)
    hi = np.where(is_log, np.log10(np.where(is_log, hi, 1.0)), hi)

    fixed = dict(fixed or {})

    def to_gains(x):
        vals = np.array(x, float)
        vals[is_log] = 10.0 ** vals[is_log]
        return {**fixed, **{k: float(v) for k, v in zip(names, vals)}}

    make_controller(controller, fixed, nominal.na)  # validates the name and the fixed gains
    h = {"hms": 6, "hmcr": 0.9, "par": 0.3, "iterations": 20, **(hsa or {})}
    bw = h.pop("bandwidth", 0.05 * (hi - lo))
    bw_min = h.pop("bandwidth_min", None)
    cache: dict = {}
    evaluated: list = []

    def evaluate(x):
        gains = to_gains(x)
        try:
            ctrl = make_controller(controller, gains, nominal.na)
        except ValueError:
            return PENALTY, None
        (_, m), = run_comparison(plant, nominal, {controller: ctrl}, reference_fn, disturbance, sim or {}).values()
        if "failure" in m or not np.isfinite(m["itae"]):
            return PENALTY, m
        return tuning_objective(m, du_weight), m

    def f(x):
        val, m = evaluate(x)
        cache[tuple(np.round(x, 12))] = m
        evaluated.append((to_gains(x), float(val)))
        return val

    t0 = time.perf_counter()
    x0 = None
    if init:
        x0 = np.array([[np.log10(float(g[k])) if (k in logs and k in g) else
                        (float(g[k]) if k in g else 0.5 * (a + c)) for k, a, c in zip(names, lo, hi)]
                       for g in init])
    res = harmony_search(f, lo, hi, hms=int(h["hms"]), hmcr=float(h["hmcr"]), par=float(h["par"]),
                         bandwidth=bw, bandwidth_min=bw_min, iterations=int(h["iterations"]), seed=seed,
                         init=x0)
    m = cache.get(tuple(np.round(res.x, 12))) or {"itae": np.nan, "mean_dforce": np.nan}
    gains = to_gains(res.x)
    return TuningResult(gains, res.f, float(m["itae"]), float(m["mean_dforce"]), res.history, res.evaluations,
                        int(seed), time.perf_counter() - t0, logs, evaluated)
