"""Tracking metrics of a simulation log (SI units; Euclidean task-space position error).

With e(t) = |x(t) - x_ref(t)| [m] and the forces F(t) [N] applied by the controller:

* rms = sqrt(mean e^2), std = standard deviation of e, max = max e;
* ITAE = int t e dt [m s^2], IASE = int e^2 dt [m^2 s], ITASE = int t e^2 dt [m^2 s^2] (eq. 53,
  trapezoidal rule on the log's time grid, t measured from the log start);
* rms_force = sqrt(mean_t mean_i F_i^2), peak_force = max |F_i|, mean_dforce = mean_t |dF/dt|_2 [N/s]
  of the efforts delivered to the plant (``log.tau``);
* mean_dcommand = mean_t |du/dt|_2 [N/s] of the controller's commanded efforts u (``log.command``
  when the run went through realistic actuation, :mod:`p2us_pin.core.sensing`; otherwise u = F and
  mean_dcommand = mean_dforce exactly). The tuning objective (eq. 52) uses it: it sees the
  controller's chatter even where slew limits and actuator lag smooth what reaches the plant.
"""

from __future__ import annotations

import numpy as np


def _trapz(y, t):
    if len(t) < 2:
        return 0.0
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def error_norm(log) -> np.ndarray:
    """Euclidean position error |x - x_ref| (n,) [m] (first three task coordinates)."""
    if log.x_ref is None:
        raise ValueError("the log has no reference (x_ref): run with a reference to compute tracking metrics")
    return np.linalg.norm(log.x[:, :3] - log.x_ref[:, :3], axis=1)


def tracking_metrics(log) -> dict:
    """Dict with keys rms, itae, iase, itase, std, max, rms_force, peak_force, mean_dforce, mean_dcommand (SI)."""
    t = np.asarray(log.t, float) - float(log.t[0]) if len(log.t) else np.zeros(0)
    e = error_norm(log)
    ok = np.isfinite(e)
    t, e = t[ok], e[ok]
    F = np.asarray(log.tau, float)[: len(log.t)][ok]
    cmd = getattr(log, "command", None)
    U = np.asarray(cmd, float)[: len(log.t)][ok] if cmd is not None and np.shape(cmd) == np.shape(log.tau) else None
    out = {
        "rms": float(np.sqrt(np.mean(e**2))) if len(e) else float("nan"),
        "itae": _trapz(t * e, t),
        "iase": _trapz(e**2, t),
        "itase": _trapz(t * e**2, t),
        "std": float(np.std(e)) if len(e) else float("nan"),
        "max": float(np.max(e)) if len(e) else float("nan"),
        "rms_force": float(np.sqrt(np.mean(F**2))) if F.size else float("nan"),
        "peak_force": float(np.max(np.abs(F))) if F.size else float("nan"),
    }
    if len(t) > 1:
        dF = np.diff(F, axis=0) / np.diff(t)[:, None]
        out["mean_dforce"] = float(np.mean(np.linalg.norm(dF, axis=1)))
        if U is None:
            out["mean_dcommand"] = out["mean_dforce"]
        else:
            dU = np.diff(U, axis=0) / np.diff(t)[:, None]
            out["mean_dcommand"] = float(np.mean(np.linalg.norm(dU, axis=1)))
    else:
        out["mean_dforce"] = out["mean_dcommand"] = float("nan")
    out["duration"] = float(t[-1]) if len(t) else 0.0
    return out
