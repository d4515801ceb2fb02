"""Closed-loop walking: the optimised gait tracked by the QP controller on the contact plant.

``run_walk(config, out)`` loads (or solves) the gait, simulates at 1 kHz, writes ``metrics.json``, ``walk.png``
and ``scene.html`` (plus the solved gait's outputs under ``gait/``) and returns the metrics dict.
The controller (:mod:`controllers.walker_qp`) sees only M, h, Jacobians and contact switches; the plant
(:mod:`contact_sim`) resolves its own contact forces.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from .contact_sim import POINTS, WalkerPlant
from .gait import ACTUATED, actuation_matrix
from ...core.results import jsonable
from .gait_io import load_trajectory, write_motion_scene
from .model import PinDynamics, joint_index, walker_model, walker_relabel
from ...controllers.walker_qp import WalkerQP

U_SWAP = np.array([3, 4, 5, 0, 1, 2])   # relabel of the actuated torques (r <-> l)


class GaitReference:
    """Plan of one step (right stance) as functions of the phase time; left steps by relabel."""

    def __init__(self, tr: list[dict]):
        self.doms = []
        t0 = 0.0
        for d in tr:
            o = np.argsort(d["t"], kind="stable")
            dd = {k: d[k][..., o] if isinstance(d[k], np.ndarray) and d[k].ndim >= 1 and d[k].shape[-1] == len(o)
                  else d[k] for k in ("t", "q", "v", "a", "u")}
            dd["f"] = {fr: f[:, o] for fr, f in d["f"].items()}
            dd["name"] = d["name"]
            dd["t0"], dd["t1"] = float(dd["t"][0]), float(dd["t"][-1])
            self.doms.append(dd)
        self.T = self.doms[-1]["t1"]
        self.bounds = [d["t0"] for d in self.doms] + [self.T]
        self.P = walker_relabel()

    def domain(self, tau):
        for i, d in enumerate(self.doms):
            if tau < d["t1"] or i == len(self.doms) - 1:
                return i
        return len(self.doms) - 1

    def _stack(self, d):
        if "X" not in d:
            d["frames"] = list(d["f"])
            d["X"] = np.vstack([d["v"], d["a"], d["u"]] + [d["f"][fr] for fr in d["frames"]])
        return d["X"]

    def at(self, tau, left: bool):
        i = self.domain(tau)
        d = self.doms[i]
        X = self._stack(d)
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
        v, a, u = x[:nv], x[nv:2 * nv], x[2 * nv:2 * nv + 6]
        f = {fr: x[2 * nv + 6 + 2 * j:2 * nv + 8 + 2 * j] for j, fr in enumerate(d["frames"])}
        if left:
            q, v, a, u = self.P @ q, self.P @ v, self.P @ a, u[U_SWAP]
            f = {_swap(fr): val for fr, val in f.items()}
        return i, q, v, a, u, f


def _swap(fr):
    return fr[:-1] + ("l" if fr.endswith("r") else "r")


PLANNED = {"flat": ("heel_r", "toe_r"), "toe": ("toe_r",), "double": ("toe_r", "heel_l")}


def simulate(tr, n_steps=20, mu=0.6, dt=1e-3, kp=400.0, kd=40.0, w_pitch=10.0, push=None, t_max=None,
             record=False):
    """Closed-loop walk.  ``push`` = (step_index, impulse_Ns, duration_s) horizontal push on the HAT."""
    model = walker_model()
    dyn_plant = PinDynamics(model)
    dyn_ctrl = PinDynamics(model)
    plant = WalkerPlant(dyn_plant, mu=mu, dt=dt)
    ref = GaitReference(tr)
    B = actuation_matrix(model)
    act_idx = [joint_index(model, n) for n in ACTUATED]
    tau_max = np.array([model.effortLimit[i] for i in act_idx])
    w_task = np.ones(model.nv)
    w_task[:2] = 0.0
    w_task[2] = w_pitch
    ctrl = WalkerQP(model.nv, act_idx, tau_max, mu=mu * 0.9, w_task=w_task)
    q = tr[0]["q"][:, 0].copy()
    v = tr[0]["v"][:, 0].copy()
    dyn_plant.kinematics(q)
    q[1] -= min(dyn_plant.frame_pos("heel_r")[1], dyn_plant.frame_pos("toe_r")[1])
    t = 0.0
    t_step0 = 0.0
    left = False
    sensed = {"heel_r", "toe_r"}
    T_end = t_max if t_max is not None else (n_steps + 1.5) * ref.T
    ticks_us, qp_us, solve_us, plant_us = [], [], [], []
    cone_viol = 0
    fell = False
    touchdowns = []          # (t, foot, heel x)
    in_contact = {p: False for p in POINTS}
    airborne_since = {"r": None, "l": 0.0}
    prev_x = {}
    step_slips = []
    foot_slip = {"r": 0.0, "l": 0.0}
    log = []
    push_t = None
    hat_fid = model.getFrameId("hat")
    hat_com_local = model.inertias[model.frames[hat_fid].parentJoint].lever.copy()
    wall0 = time.perf_counter()
    nticks = 0
    while t < T_end:
        tau_ph = t - t_step0
        if tau_ph >= ref.T:
            t_step0 += ref.T
            tau_ph -= ref.T
            left = not left
        di, q_r, v_r, a_r, u_r, f_r = ref.at(tau_ph, left)
        dname = ref.doms[di]["name"]
        planned = [(_swap(p) if left else p) for p in PLANNED[dname]]
        cset = [p for p in planned if p in sensed] or [p for p in planned]
        # --- controller inputs (computed here with Pinocchio; the QP sees matrices only) ---
        tc = time.perf_counter()
        M = dyn_ctrl.mass(q)
        hv = dyn_ctrl.nle(q, v)
        dyn_ctrl.kinematics(q, v)
        Jp = {p: dyn_ctrl.frame_jac(p) for p in cset}
        dp = {p: dyn_ctrl.frame_dJv(p) for p in cset}
        Jc = np.vstack([Jp[p] for p in cset])
        rows, drift = [], []
        for foot in ("r", "l"):
            pts = [p for p in cset if p.endswith(foot)]
            if len(pts) == 2:      # flat foot: its planar 3 DOF = heel x, z and toe z
                rows += [Jp[f"heel_{foot}"], Jp[f"toe_{foot}"][1:]]
                drift += [dp[f"heel_{foot}"], dp[f"toe_{foot}"][1:]]
            elif len(pts) == 1:
                rows.append(Jp[pts[0]])
                drift.append(dp[pts[0]])
        Jh = np.vstack(rows) if rows else np.zeros((0, model.nv))
        dJh = np.concatenate(drift) if drift else np.zeros(0)
        a_des = a_r + kp * (q_r - q) + kd * (v_r - v)
        f_ref = np.concatenate([f_r.get(p, np.zeros(2)) for p in cset])
        tau, a_qp, f_qp = ctrl.solve(M, hv, Jc, Jh, dJh, v, a_des, f_ref)
        ticks_us.append((time.perf_counter() - tc) * 1e6)
        qp_us.append(ctrl.last_info["tick_us"])
        solve_us.append(ctrl.last_info["solve_us"])
        # --- push ---
        f_ext = None
        nstep = len(touchdowns)
        if push is not None and nstep >= push[0]:
            if push_t is None:
                push_t = t
            if t - push_t < push[2]:
                # horizontal force F at the HAT centre of mass: generalised force J_com^T [F, 0, 0]
                dyn_plant.kinematics(q)
                J6 = pin.getFrameJacobian(model, dyn_plant.data, hat_fid, pin.LOCAL_WORLD_ALIGNED)
                r = dyn_plant.data.oMf[hat_fid].rotation @ hat_com_local
                Fx = push[1] / push[2]
                # linear velocity of the COM point = J_lin + omega x r; in the plane x-row: J_x + r_z * J_pitch
                f_ext = (J6[0] + r[2] * J6[4]) * Fx
        # --- plant ---
        tp = time.perf_counter()
        q, v = plant.step(q, v, B @ tau, f_ext)
        plant_us.append((time.perf_counter() - tp) * 1e6)
        t += dt
        nticks += 1
        forces = plant.last["forces"]
        sensed = {p for p, f in forces.items() if f[1] > 1.0}
        for p, f in forces.items():
            if f[1] > 1e-6 and abs(f[0]) > mu * f[1] * (1 + 1e-6) + 1e-6:
                cone_viol += 1
        # slip and touchdowns (positions at the start of the step, from the plant's kinematics)
        pos = plant.last["pos"]
        for foot in ("r", "l"):
            on = any(forces[f"{k}_{foot}"][1] > 1.0 for k in ("heel", "toe"))
            was = any(in_contact[f"{k}_{foot}"] for k in ("heel", "toe"))
            if on and not was:
                last_foot = touchdowns[-1][1] if touchdowns else "r"
                if airborne_since[foot] is not None and t - airborne_since[foot] > 0.05 and foot != last_foot:
                    touchdowns.append((t, foot, float(pos[f"heel_{foot}"][0])))
                    step_slips.append(foot_slip[foot])
                    foot_slip[foot] = 0.0
                airborne_since[foot] = None
            if not on and was:
                airborne_since[foot] = t
        for p in POINTS:
            x = float(pos[p][0])
            on = forces[p][1] > 1.0
            if on and in_contact[p] and p in prev_x:
                foot_slip[p[-1]] = max(foot_slip[p[-1]], 0.0) + abs(x - prev_x[p])
            prev_x[p] = x
            in_contact[p] = on
        if record and nticks % 5 == 0:
            log.append((t, q.copy(), tau.copy(), {p: f.copy() for p, f in forces.items()}))
        if q[1] < 0.55 or abs(q[2]) > 0.8 or not np.all(np.isfinite(q)):
            fell = True
            break
        if len(touchdowns) >= n_steps and t_max is None:
            break
    wall = time.perf_counter() - wall0
    if record and (not log or log[-1][0] != t):
        log.append((t, q.copy(), tau.copy(), {p: f.copy() for p, f in forces.items()}))
    step_slips = step_slips[1:] + [max(foot_slip.values())]
    xs = [x for _, _, x in touchdowns]
    steps_len = np.diff(xs) if len(xs) > 1 else np.array([])
    planned_L = float(tr[-1]["q"][0, -1] - tr[0]["q"][0, 0])
    res = {
        "steps": len(touchdowns), "fell": bool(fell), "sim_time_s": t, "wall_s": wall,
        "real_time_factor": t / wall if wall > 0 else None,
        "max_slip_per_step_m": float(max(step_slips)) if step_slips else 0.0,
        "friction_cone_violations": int(cone_viol),
        "mean_step_length_m": float(np.mean(steps_len)) if len(steps_len) else 0.0,
        "planned_step_length_m": planned_L,
        "step_lengths_m": steps_len.tolist(),
        "qp_tick_us_median": float(np.median(qp_us)), "qp_tick_us_p95": float(np.percentile(qp_us, 95)),
        "controller_tick_us_median": float(np.median(ticks_us)),
        "qp_solve_us_median": float(np.median(solve_us)),
        "plant_step_us_median": float(np.median(plant_us)),
        "ticks": nticks,
    }
    if res["planned_step_length_m"] > 0 and res["mean_step_length_m"] > 0:
        res["step_length_error_rel"] = abs(res["mean_step_length_m"] / planned_L - 1)
    if record:
        res["_log"] = log
        res["_touchdowns"] = touchdowns
    return res


def walk_from_config(cfg) -> tuple[dict, dict]:
    """The walk of a validated ``walker_walk`` config (:class:`~p2us_pin.families.walker.kinds.WalkFile`).

    Returns (metrics, log): the JSON-ready metrics and ``{"records": [(t, q, tau, forces)...],
    "gait_files": {name: bytes}}`` (the solved gait's outputs when the gait is solved here).
    """
    import tempfile

    w, c, p = cfg.walk, cfg.control, cfg.push
    gait_files: dict = {}
    if w.trajectory:
        tr = load_trajectory(Path(w.trajectory))
    else:
        from .gait_io import optimize_gait

        with tempfile.TemporaryDirectory() as td:
            optimize_gait(w.gait_config, Path(td))
            tr = load_trajectory(Path(td) / "trajectory.npz")
            gait_files = {f.name: f.read_bytes() for f in Path(td).iterdir() if f.is_file()}
    record = cfg.outputs.plots or cfg.outputs.scene
    res = simulate(tr, n_steps=w.steps, mu=w.mu, dt=w.dt, kp=c.kp, kd=c.kd, w_pitch=c.w_pitch, record=record)
    log = res.pop("_log", None)
    res.pop("_touchdowns", None)
    if p.max_impulse_Ns > 0 and not res["fell"]:
        res["push"] = push_search(tr, p.after_steps, p.duration_s, p.max_impulse_Ns, p.bisection_iters, w.mu, w.dt,
                                  c.kp, c.kd, c.w_pitch)
    return jsonable(res), {"records": log, "gait_files": gait_files}


def write_walk_outputs(out: Path, cfg, metrics: dict, log: dict | None) -> None:
    """``metrics.json``, ``walk.png``, ``scene.html`` and the solved gait's files under ``gait/``."""
    out = Path(out)
    (out / "metrics.json").write_text(json.dumps(jsonable(metrics), indent=2))
    log = log or {}
    if log.get("gait_files"):
        (out / "gait").mkdir(exist_ok=True)
        for name, data in log["gait_files"].items():
            (out / "gait" / name).write_bytes(data)
    recs = log.get("records")
    if recs and cfg.outputs.plots:
        plot_walk(out, recs, cfg.walk.mu)
    if recs and cfg.outputs.scene:
        write_walk_scene(out / "scene.html", recs, cfg.outputs.scene_fps)


def write_walk_scene(path: Path, log, fps: int = 25) -> int:
    """scene.html of the recorded closed-loop walk (``simulate(record=True)`` log: (t, q, tau, forces)
    every 5 ticks and the final state), sampled at ``fps``; non-finite states (a fall) are dropped."""
    t = np.array([e[0] for e in log])
    q = np.array([e[1] for e in log])
    ok = np.all(np.isfinite(q), axis=1)
    return write_motion_scene(path, "walker", t[ok], q[ok], fps, label="walk")


def push_search(tr, after, dur, imax, iters, mu, dt, kp, kd, w_pitch):
    """Largest forward HAT impulse (bisection) after which the walker keeps walking 3 more steps
    without falling (recovered within 3 steps: step lengths back within 10 % of the plan)."""
    def ok(imp):
        r = simulate(tr, n_steps=after + 6, mu=mu, dt=dt, kp=kp, kd=kd, w_pitch=w_pitch, push=(after, imp, dur))
        if r["fell"] or r["steps"] < after + 6:
            return False, r
        L = np.array(r["step_lengths_m"])
        tail = L[after + 2:]
        return bool(len(tail) and np.all(np.abs(tail / r["planned_step_length_m"] - 1) < 0.10)), r
    lo, hi = 0.0, imax
    good, _ = ok(hi)
    if good:
        return {"max_recovered_impulse_Ns": hi, "searched_up_to_Ns": imax, "duration_s": dur}
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        g, _ = ok(mid)
        lo, hi = (mid, hi) if g else (lo, mid)
    return {"max_recovered_impulse_Ns": lo, "first_failed_Ns": hi, "duration_s": dur, "after_steps": after}


def plot_walk(out: Path, log, mu):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = np.array([x[0] for x in log])
    q = np.array([x[1] for x in log])
    tau = np.array([x[2] for x in log])
    model = walker_model()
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
