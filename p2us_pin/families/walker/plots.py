"""Figures of the walker family (matplotlib, Agg): the optimised gait and the closed-loop walk.

* ``joints_torques.png`` — joint angles [deg] and torques [N m] of the plan, domain boundaries dashed;
* ``grf_cop.png`` (walker gaits) — each contact point's f_z and |f_x| against the cone mu f_z, and the
  centre of pressure x [m];
* ``walk.png`` — the walk's joint angles, torques, f_z against |f_x| / mu per contact point (the friction
  cone) and the centre of pressure of each foot from its heel.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .models import ACTUATED, POINTS, plane_position, robot_of

KELLY5_TORQUES = ["knee_st", "hip_st", "hip_sw", "knee_sw"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_gait(out: Path, tr, model: str, mu: float | None) -> None:
    plt = _plt()
    robot = robot_of(model)
    pm = robot.model
    names = [pm.names[j] for j in range(1, pm.njoints)]
    t = np.concatenate([d["t"] for d in tr])
    q = np.hstack([d["q"] for d in tr])
    u = np.hstack([d["u"] for d in tr])
    fig, ax = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for i, n in enumerate(names):
        if n.startswith("base_") and n != "base_pitch":
            continue
        ax[0].plot(t, np.rad2deg(q[i]), label=n)
    ax[0].set_ylabel("angle [deg]"); ax[0].legend(fontsize=7, ncol=3); ax[0].grid(alpha=.3)
    for i, n in enumerate(KELLY5_TORQUES if model == "kelly5" else list(ACTUATED)):
        ax[1].plot(t, u[i], label=n)
    ax[1].set_ylabel("torque [N m]"); ax[1].set_xlabel("t [s]"); ax[1].legend(fontsize=7, ncol=3); ax[1].grid(alpha=.3)
    for d in tr[1:]:
        for a in ax:
            a.axvline(d["t"][0], color="k", lw=.5, ls="--")
    fig.tight_layout(); fig.savefig(out / "joints_torques.png", dpi=110); plt.close(fig)
    if model != "walker":
        return
    fig, ax = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    cop_t, cop_x = [], []
    for d in tr:
        for fr, f in d["f"].items():
            ax[0].plot(d["t"], f[1], label=f"{fr} f_z ({d['name']})")
            ax[0].plot(d["t"], np.abs(f[0]), ls=":", label=f"{fr} |f_x|")
            ax[0].plot(d["t"], mu * f[1], ls="--", lw=.6, color="gray")
        for j in range(len(d["t"])):
            fz = sum(f[1, j] for f in d["f"].values())
            if fz > 1e-6:
                cop_t.append(d["t"][j])
                cop_x.append(sum(f[1, j] * plane_position(robot, d["q"][:, j], fr)[0]
                                 for fr, f in d["f"].items()) / fz)
    ax[0].set_ylabel("force [N]  (dashed: mu f_z)"); ax[0].legend(fontsize=6, ncol=2); ax[0].grid(alpha=.3)
    ax[1].plot(cop_t, cop_x, "o-", ms=3)
    ax[1].set_ylabel("COP x [m]"); ax[1].set_xlabel("t [s]"); ax[1].grid(alpha=.3)
    fig.tight_layout(); fig.savefig(out / "grf_cop.png", dpi=110); plt.close(fig)


def plot_walk(out: Path, log, mu: float) -> None:
    """``walk.png`` from the walk's log: (t, q, tau, forces) tuples."""
    plt = _plt()
    t = np.array([x[0] for x in log])
    q = np.array([x[1] for x in log])
    tau = np.array([x[2] for x in log])
    model = robot_of("walker").model
    fig, ax = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    for j in range(2, model.nv):
        ax[0].plot(t, np.rad2deg(q[:, j]), lw=.8, label=model.names[j + 1])
    ax[0].set_ylabel("angle [deg]"); ax[0].legend(fontsize=6, ncol=4)
    for i, n in enumerate(ACTUATED):
        ax[1].plot(t, tau[:, i], lw=.8, label=n)
    ax[1].set_ylabel("torque [N m]"); ax[1].legend(fontsize=6, ncol=3)
    for p in POINTS:
        f = np.array([x[3][p] for x in log])
        ax[2].plot(t, f[:, 1], lw=.8, label=f"{p} f_z")
        ax[2].plot(t, np.abs(f[:, 0]) / mu, lw=.5, ls=":", label=f"{p} |f_x|/mu")
    ax[2].set_ylabel("GRF [N]  (cone: |f_x|/mu <= f_z)"); ax[2].legend(fontsize=6, ncol=4)
    ax[2].set_ylim(-50, 3 * 70 * 9.81)   # touch-down impulses (one tick) are clipped
    # centre of pressure of each foot relative to its heel (heel 0, toe 0.21 m)
    for foot in ("r", "l"):
        fh = np.array([x[3][f"heel_{foot}"][1] for x in log])
        ft = np.array([x[3][f"toe_{foot}"][1] for x in log])
        tot = fh + ft
        cop = np.where(tot > 1.0, 0.21 * ft / np.maximum(tot, 1e-9), np.nan)
        ax[3].plot(t, cop, lw=.8, label=f"COP foot {foot} (from heel)")
    ax[3].axhline(0, color="k", lw=.5); ax[3].axhline(0.21, color="k", lw=.5)
    ax[3].set_ylabel("COP [m]"); ax[3].set_xlabel("t [s]"); ax[3].legend(fontsize=6)
    fig.tight_layout(); fig.savefig(out / "walk.png", dpi=110); plt.close(fig)
