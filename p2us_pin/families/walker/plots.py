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
    tq_names = KELLY5_TORQUES if model == "kelly5" else list(ACTUATED)
    # one colour per joint, the same in both panels (a torque is named after the joint it drives)
    shown = [n for n in names if not (n.startswith("base_") and n != "base_pitch")]
    palette = plt.get_cmap("tab10").colors
    colour = {n: palette[k % 10] for k, n in enumerate(dict.fromkeys(shown + list(tq_names)))}
    for i, n in enumerate(names):
        if n in shown:
            ax[0].plot(t, np.rad2deg(q[i]), color=colour[n], label=n)
    ax[0].set_ylabel("joint angle [deg]"); ax[0].legend(fontsize=7, ncol=3); ax[0].grid(alpha=.3)
    for i, n in enumerate(tq_names):
        ax[1].plot(t, u[i], color=colour[n], label=n)
    ax[1].set_ylabel("joint torque [N m]"); ax[1].set_xlabel("t [s]"); ax[1].legend(fontsize=7, ncol=3)
    ax[1].grid(alpha=.3)
    for d in tr[1:]:
        for a in ax:
            a.axvline(d["t"][0], color="k", lw=.5, ls="--")
        ax[0].annotate(f"{d.get('name', 'phase')} starts", (d["t"][0], 1.0), xycoords=("data", "axes fraction"),
                       xytext=(3, -10), textcoords="offset points", fontsize=7)
    fig.suptitle(f"{model} gait: joint angles and torques over one step (dashed: phase boundaries)", fontsize=10)
    fig.tight_layout(); fig.savefig(out / "joints_torques.png", dpi=110); plt.close(fig)
    if model != "walker":
        return
    fig, ax = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    cop_t, cop_x = [], []
    palette = plt.get_cmap("tab10").colors
    contact_colour: dict = {}
    for d in tr:
        for fr, f in d["f"].items():
            first = fr not in contact_colour  # one colour and one legend entry per contact point
            c = contact_colour.setdefault(fr, palette[len(contact_colour) % 10])
            ax[0].plot(d["t"], f[1], color=c, label=f"{fr} f_z" if first else None)
            ax[0].plot(d["t"], np.abs(f[0]), color=c, ls=":", label=f"{fr} |f_x|" if first else None)
            ax[0].plot(d["t"], mu * f[1], ls="--", lw=.6, color="gray", label="mu f_z" if first and not
                       contact_colour.keys() - {fr} else None)
        for j in range(len(d["t"])):
            fz = sum(f[1, j] for f in d["f"].values())
            if fz > 1e-6:
                cop_t.append(d["t"][j])
                cop_x.append(sum(f[1, j] * plane_position(robot, d["q"][:, j], fr)[0]
                                 for fr, f in d["f"].items()) / fz)
    ax[0].set_ylabel("force [N]  (dashed: mu f_z)"); ax[0].legend(fontsize=6, ncol=2); ax[0].grid(alpha=.3)
    ax[1].plot(cop_t, cop_x, "o-", ms=3)
    ax[1].set_ylabel("COP x [m]"); ax[1].set_xlabel("t [s]"); ax[1].grid(alpha=.3)
    fig.suptitle("walker gait: ground reaction forces and centre of pressure", fontsize=10)
    fig.tight_layout(); fig.savefig(out / "grf_cop.png", dpi=110); plt.close(fig)


def plot_walk(out: Path, log, mu: float, push: tuple | None = None, zoom_s: float = 4.0) -> None:
    """``walk.png`` from the walk's log: (t, q, tau, forces) tuples; the first ``zoom_s`` seconds (a walk
    of 20 steps does not fit one readable plot: the whole series is ``timeseries_walk.npz``), with the
    push window ``(t0, duration)`` shaded and the window moved to show it."""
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
    ax[2].text(0.99, 0.97, "touch-down impulses (one tick) clipped", transform=ax[2].transAxes, ha="right",
               va="top", fontsize=7, color="#555")
    lo = 0.0
    if push is not None and push[0] is not None:
        t0, dur = float(push[0]), float(push[1])
        lo = max(0.0, t0 - 0.4 * zoom_s)
        for a in ax:
            a.axvspan(t0, t0 + dur, color="#ff7f0e", alpha=0.25, lw=0, label="push" if a is ax[3] else None)
        ax[3].legend(fontsize=6)
    hi = min(float(t[-1]), lo + zoom_s)
    for a in ax:
        a.set_xlim(lo, hi)
        a.grid(alpha=.3)
    fig.suptitle(f"closed-loop walk, t = {lo:.1f} .. {hi:.1f} s of {float(t[-1]):.1f} s (all of it: "
                 "timeseries_walk.npz)", fontsize=10)
    fig.tight_layout(); fig.savefig(out / "walk.png", dpi=110); plt.close(fig)


def plot_push_study(path: Path, study: dict) -> None:
    """``push_study.png``: the recovered impulse per gait phase, forward above the axis, backward below
    (open markers: lower bounds, the search limit was recovered)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for d, sign, colour in (("forward", 1, "tab:blue"), ("backward", -1, "tab:red")):
        rows = sorted((r for r in study["rows"] if r["direction"] == d), key=lambda r: r["phase"])
        if not rows:
            continue
        ph = [r["phase"] for r in rows]
        val = [sign * r["max_recovered_Ns"] for r in rows]
        ax.plot(ph, val, "-o", color=colour, label=f"{d} push")
        lb = [(p, v) for p, v, r in zip(ph, val, rows) if r["lower_bound"]]
        if lb:
            ax.plot(*zip(*lb), "o", mfc="white", color=colour, label=f"{d}: search limit reached")
    ax.axhline(0, color="k", lw=.5)
    ax.set_xlabel("gait phase at the push (fraction of the step after the heel strike)")
    ax.set_ylabel("recovered impulse [N s] (backward < 0)")
    ax.grid(alpha=.3); ax.legend(fontsize=8)
    fig.tight_layout(); fig.savefig(path, dpi=110); plt.close(fig)
