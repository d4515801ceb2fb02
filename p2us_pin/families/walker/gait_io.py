"""Configuration parsing, ``optimize_gait`` and the gait outputs (gait.json, trajectory.npz, plots, scene.html)."""
from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np

from ...core.errors import ConfigError, FileError
from ...core.files import file_errors, read_npz
from ...core.results import jsonable


# --- config helpers ---------------------------------------------------------------------------------
class TrackedConfig(dict):
    """A parsed TOML table that remembers which dotted keys were read (to reject unknown keys)."""

    def __init__(self, data: dict, path: Path):
        super().__init__(data)
        self.path = Path(path)
        self.used: set[str] = set()


def load_toml(path) -> TrackedConfig:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file not found: {path}")
    try:
        with open(path, "rb") as fh:
            return TrackedConfig(tomllib.load(fh), path)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path.name}: TOML syntax error: {e}") from None


def _leaf_keys(d: dict, prefix: str = "") -> list[str]:
    out = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        out += _leaf_keys(v, key + ".") if isinstance(v, dict) else [key]
    return out


def check_unknown_keys(cfg, allowed=("scenario.kind", "scenario.description", "scenario.seed")) -> None:
    """Raise ConfigError for a key that nothing read, with a did-you-mean among the keys that were."""
    if not isinstance(cfg, TrackedConfig):
        return
    import difflib

    for key in _leaf_keys(cfg):
        if key in cfg.used or key in allowed:
            continue
        close = difflib.get_close_matches(key, sorted(cfg.used), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else f" (known keys: {', '.join(sorted(cfg.used))})"
        raise ConfigError(f"{cfg.path.name}: unknown key '{key}'{hint}")


def get(cfg: dict, key: str, default=None, kind=None, lo=None, hi=None, choices=None, required=False):
    """Dotted-key lookup with validation; raises ConfigError (a ValueError) naming the key."""
    if isinstance(cfg, TrackedConfig):
        cfg.used.add(key)
    cur = cfg
    parts = key.split(".")
    for p in parts:
        if not isinstance(cur, dict) or p not in cur:
            if required:
                raise ConfigError(f"{key}: missing")
            return default
        cur = cur[p]
    val = cur
    if kind is float:
        if isinstance(val, bool) or not isinstance(val, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {val!r}")
        val = float(val)
        if not math.isfinite(val):
            raise ConfigError(f"{key}: must be a finite number (NaN and inf are not allowed), got {val!r}")
    elif kind is int:
        if isinstance(val, bool) or not isinstance(val, int):
            raise ConfigError(f"{key}: expected an integer, got {val!r}")
    elif kind is bool:
        if not isinstance(val, bool):
            raise ConfigError(f"{key}: expected true/false, got {val!r}")
    elif kind is str:
        if not isinstance(val, str):
            raise ConfigError(f"{key}: expected a string, got {val!r}")
    if lo is not None and val < lo:
        raise ConfigError(f"{key}: must be >= {lo}, got {val!r}")
    if hi is not None and val > hi:
        raise ConfigError(f"{key}: must be <= {hi}, got {val!r}")
    if choices is not None and val not in choices:
        raise ConfigError(f"{key}: must be one of {list(choices)}, got {val!r}")
    return val


def _int_list(cfg, key, n, default, lo=1):
    val = get(cfg, key, default)
    if not isinstance(val, list) or len(val) != n or not all(isinstance(x, int) and not isinstance(x, bool) for x in val):
        raise ConfigError(f"{key}: expected a list of {n} integers, got {val!r}")
    if any(x < lo for x in val):
        raise ConfigError(f"{key}: every entry must be >= {lo}, got {val!r}")
    return tuple(val)


def _pair_list(cfg, key, n, default):
    val = get(cfg, key, default)
    ok = isinstance(val, list) and len(val) == n and all(
        isinstance(p, list) and len(p) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in p)
        and 0 < p[0] <= p[1] for p in val)
    if not ok:
        raise ConfigError(f"{key}: expected {n} pairs [min, max] with 0 < min <= max, got {val!r}")
    return tuple(tuple(float(x) for x in p) for p in val)


def solver_opts(cfg) -> dict:
    return {"ipopt.tol": get(cfg, "solver.tol", 1e-9, float, lo=1e-14, hi=1e-2),
            "ipopt.max_iter": get(cfg, "solver.max_iter", 3000, int, lo=1)}


# --- optimize_gait ----------------------------------------------------------------------------------
def optimize_gait(config_path, out: Path | None = None) -> dict:
    """Solve the gait NLP described by a TOML config; writes outputs to ``out`` when given."""
    cfg = load_toml(config_path)
    model = get(cfg, "problem.model", "kelly5", str, choices=("kelly5", "walker"))
    method = get(cfg, "collocation.method", "hs_separated", str,
                 choices=("trapezoid", "hs_separated", "hs_compressed"))
    multistart = get(cfg, "solver.multistart", 0, int, lo=0, hi=50)
    seed = get(cfg, "solver.seed", 0, int, lo=0)
    opts = solver_opts(cfg)
    plots = get(cfg, "output.plots", True, bool)
    scene, scene_fps, scene_steps = scene_options(cfg, default_steps=4 if model == "walker" else 1)
    if model == "kelly5" and scene_steps != 1:
        raise ConfigError(f"output.scene_steps: the kelly5 chain is rooted at the stance foot, its scene shows "
                         f"one step (set 1), got {scene_steps}")
    if model == "kelly5":
        from .kelly5 import solve_kelly5
        N = get(cfg, "collocation.segments", 25, int, lo=2, hi=2000)
        coarse = get(cfg, "solver.coarse_segments", 0, int, lo=0, hi=2000)
        check_unknown_keys(cfg)
        prob, res = solve_kelly5(method, N, multistart=multistart, seed=seed, coarse_N=coarse or None, opts=opts)
        tr = prob.analyse(res)
        summary = {k: res[k] for k in ("objective", "iterations", "wall_s", "method", "segments", "status",
                                       "max_local_error")}
        summary.update({"model": "kelly5", "success": res["success"], "build_s": res["build_s"],
                        "local_errors": [float(x) for x in res["local_errors"]],
                        "step_length_m": prob.L, "step_time_s": prob.T, "speed_mps": prob.L / prob.T,
                        "heel_strike_impulse_Ns": res["impulse"],
                        "peak_torques_Nm": np.max(np.abs(tr[0]["u"]), axis=1).round(4).tolist()})
        mu = None
    else:
        from .gait import GaitSpec, WalkerGaitProblem
        spec = walker_spec(cfg, method)
        import time as _t
        t0 = _t.perf_counter()
        prob = WalkerGaitProblem(spec, opts)
        build_s = _t.perf_counter() - t0
        coarse = get(cfg, "solver.coarse_segments", None)
        check_unknown_keys(cfg)
        w0 = None
        total_wall, total_it = 0.0, 0
        if coarse is not None:
            from .collocation import warm_start
            cspec = walker_spec(cfg, method)
            cspec.N = _int_list(cfg, "solver.coarse_segments", 3, None)
            cprob = WalkerGaitProblem(cspec, opts)
            cres = cprob.solve()
            total_wall += cres["wall_s"]
            total_it += cres["iterations"]
            if cres["success"]:
                w0 = warm_start(prob.col, cprob.col, cres["w"])
        res = prob.solve(w0)
        total_wall += res["wall_s"]
        total_it += res["iterations"]
        rng = np.random.default_rng(seed)
        base = prob.nominal_guess() if w0 is None else w0
        for _ in range(multistart):
            r = prob.solve(base + rng.normal(0, 0.05, base.shape) * (np.abs(base) + 0.05))
            total_wall += r["wall_s"]
            total_it += r["iterations"]
            if r["success"] and (not res["success"] or r["objective"] < res["objective"]):
                res = r
        tr = prob.analyse(res)
        summary = {k: res[k] for k in ("objective", "iterations", "wall_s", "method", "segments", "status",
                                       "max_local_error")}
        summary.update({"model": "walker", "success": res["success"], "total_wall_s": total_wall,
                        "build_s": build_s,
                        "total_iterations": total_it, "multistart": multistart})
        for k in ("max_local_error_per_domain", "step_length_m", "step_time_s", "speed_mps",
                  "domain_durations_s", "peak_torques_Nm", "friction_cone_margin_N", "min_normal_force_N",
                  "contact_height_drift_m", "impulses_Ns"):
            summary[k] = res[k]
        summary["domains"] = [d.name for d in prob.col.domains]
        mu = spec.mu
    summary = jsonable(summary)
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "gait.json").write_text(json.dumps(summary, indent=2))
        save_trajectory(out / "trajectory.npz", tr, res["w"], model)
        if plots:
            plot_gait(out, tr, model, mu)
        if scene:
            write_gait_scene(out / "scene.html", tr, model, scene_steps, scene_fps)
    return summary


def scene_options(cfg, default_steps=1, section="output", default=False):
    """``[<section>] scene`` (bool), ``scene_fps`` (5..25 frames per second), ``scene_steps`` (>= 1)."""
    if isinstance(cfg.get(section), dict) and "animation" in cfg[section]:
        raise ConfigError(f"{section}.animation: renamed to {section}.scene (writes scene.html through p2us_pin.scene)")
    return (get(cfg, f"{section}.scene", default, bool), get(cfg, f"{section}.scene_fps", 25, int, lo=5, hi=25),
            get(cfg, f"{section}.scene_steps", default_steps, int, lo=1, hi=100))


def walker_spec(cfg, method):
    from .gait import GaitSpec
    d = GaitSpec()
    return GaitSpec(
        speed=get(cfg, "gait.speed", d.speed, float, lo=0.1, hi=3.0),
        mu=get(cfg, "gait.mu", d.mu, float, lo=0.05, hi=2.0),
        clearance=get(cfg, "gait.clearance", d.clearance, float, lo=0.0, hi=0.2),
        pitch_max_deg=get(cfg, "gait.hat_pitch_max_deg", d.pitch_max_deg, float, lo=0.0, hi=45.0),
        N=_int_list(cfg, "collocation.segments", 3, list(d.N)),
        T_bounds=_pair_list(cfg, "collocation.duration_bounds", 3, [list(x) for x in d.T_bounds]),
        T_guess=tuple(get(cfg, "collocation.duration_guess", list(d.T_guess))),
        L_bounds=tuple(_pair_list(cfg, "gait.step_length_bounds", 1, [list(d.L_bounds)])[0]),
        objective=get(cfg, "gait.objective", d.objective, str, choices=("effort", "work")),
        time_weight=get(cfg, "gait.time_weight", d.time_weight, float, lo=0.0),
        accel_weight=get(cfg, "gait.accel_weight", d.accel_weight, float, lo=0.0),
        baumgarte=get(cfg, "collocation.baumgarte", d.baumgarte, float, lo=0.0, hi=1e3),
        method=method,
        torque_scale=get(cfg, "gait.torque_scale", d.torque_scale, float, lo=0.01, hi=10.0),
    )


def save_trajectory(path, tr, w, model):
    arrs = {"w": w, "model": np.array(model)}
    for i, d in enumerate(tr):
        p = f"d{i}_{d['name']}_"
        for k in ("t", "q", "v", "a", "u", "mid"):
            arrs[p + k] = d[k]
        for fr, f in d["f"].items():
            arrs[p + "f_" + fr] = f
    np.savez(path, **arrs)


def load_trajectory(path):
    """Inverse of :func:`save_trajectory`: list of per-domain dicts. An unreadable, empty or
    corrupted file is a one-line :class:`~p2us_pin.core.errors.FileError` naming it."""
    z = read_npz(path, "trajectory")
    doms = {}
    with file_errors(path, "read trajectory"):
        for key in z:
            if not key.startswith("d"):
                continue
            head, rest = key.split("_", 1)
            i = int(head[1:])
            name, field = rest.split("_", 1)
            d = doms.setdefault(i, {"name": name, "f": {}})
            if field.startswith("f_"):
                d["f"][field[2:]] = z[key]
            else:
                d[field] = z[key]
            if not (np.issubdtype(z[key].dtype, np.number) or z[key].dtype == bool):
                raise ValueError(f"array '{key}' does not hold numbers")
    if not doms:
        raise FileError(f"cannot read trajectory {path}: no gait domains (arrays d0_...); not a trajectory.npz "
                        "written by optimize-gait")
    return [doms[i] for i in sorted(doms)]


# --- plots ------------------------------------------------------------------------------------------
def plot_gait(out: Path, tr, model, mu):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from .model import kelly5_model, walker_model
    pm = kelly5_model() if model == "kelly5" else walker_model()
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
    unames = ["knee_st", "hip_st", "hip_sw", "knee_sw"] if model == "kelly5" else \
        ["hip_r", "knee_r", "ankle_r", "hip_l", "knee_l", "ankle_l"]
    for i, n in enumerate(unames):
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
    from .model import PinDynamics
    dyn = PinDynamics(pm)
    for d in tr:
        for fr, f in d["f"].items():
            ax[0].plot(d["t"], f[1], label=f"{fr} f_z ({d['name']})")
            ax[0].plot(d["t"], np.abs(f[0]), ls=":", label=f"{fr} |f_x|")
            ax[0].plot(d["t"], mu * f[1], ls="--", lw=.6, color="gray")
        for j in range(len(d["t"])):
            dyn.kinematics(d["q"][:, j])
            fz = sum(f[1, j] for f in d["f"].values())
            if fz > 1e-6:
                cop_t.append(d["t"][j])
                cop_x.append(sum(f[1, j] * dyn.frame_pos(fr)[0] for fr, f in d["f"].items()) / fz)
    ax[0].set_ylabel("force [N]  (dashed: mu f_z)"); ax[0].legend(fontsize=6, ncol=2); ax[0].grid(alpha=.3)
    ax[1].plot(cop_t, cop_x, "o-", ms=3)
    ax[1].set_ylabel("COP x [m]"); ax[1].set_xlabel("t [s]"); ax[1].grid(alpha=.3)
    fig.tight_layout(); fig.savefig(out / "grf_cop.png", dpi=110); plt.close(fig)


class MotionLog:
    """Minimal log for :func:`p2us_pin.scene.scene_html`: times ``t`` (n,) [s], full configurations ``q``
    (n, nq) of the robot's Pinocchio model, hip-centre trace ``x`` (n, 3) [m]."""

    def __init__(self, t, q, x):
        self.t, self.q, self.x = np.asarray(t, float), np.asarray(q, float), np.asarray(x, float)


#: joint whose origin is the hip centre (walker: the HAT origin; kelly5: the stance hip)
HIP_JOINT = {"walker": "base_pitch", "kelly5": "stance_hip"}


def hip_trace(pin_model, q: np.ndarray, model: str) -> np.ndarray:
    """World positions (n, 3) of the hip centre for configurations q (n, nq), by forward kinematics."""
    import pinocchio as pin
    jid = pin_model.getJointId(HIP_JOINT[model])
    data = pin_model.createData()
    out = np.empty((len(q), 3))
    for i, qq in enumerate(q):
        pin.forwardKinematics(pin_model, data, qq)
        out[i] = data.oMi[jid].translation
    return out


def gait_motion(tr, model: str, steps: int = 1):
    """Knot times (n,) and configurations (n, nq) of ``steps`` consecutive steps of the optimised gait.

    One step is the right-stance plan (knots and Hermite-Simpson midpoints, sorted in time).  Step k of a
    walker gait is the plan relabelled k times (legs swapped, ``walker_relabel``) and shifted forward by
    k L, L = x(T) - x(0) the planned step length, and delayed by k T; periodicity of the NLP makes the
    pieces join.  Kelly's chain is rooted at the stance foot, so it has one step only.
    """
    t = np.concatenate([d["t"] for d in tr])
    q = np.hstack([d["q"] for d in tr]).T
    o = np.argsort(t, kind="stable")
    t, q = t[o] - t[o][0], q[o]
    if model != "walker" or steps == 1:
        return t, q
    from .model import walker_model, walker_relabel
    P = walker_relabel(walker_model())
    T, L = float(t[-1]), float(q[-1, 0] - q[0, 0])
    ts, qs = [], []
    for k in range(steps):
        qk = q @ P.T if k % 2 else q.copy()
        qk[:, 0] += k * L
        ts.append(t + k * T)
        qs.append(qk)
    return np.concatenate(ts), np.vstack(qs)


def ground_extra(x: np.ndarray, margin: float = 1.0) -> dict:
    """Flat ground (top face z = 0) under a trace x (n, 3), ``margin`` metres beyond it in x."""
    lo, hi = float(np.min(x[:, 0])) - margin, float(np.max(x[:, 0])) + margin
    return {"center": [0.5 * (lo + hi), 0.0, 0.0], "size": [hi - lo, 1.2]}


def side_view(x: np.ndarray) -> dict:
    """Camera looking at the sagittal plane from the robot's right (-y), slightly from the front and above,
    centred on the hip trace x (n, 3) and far enough back (2.9 m, or 0.75 times the trace length) to
    show all of it."""
    x0, x1 = float(np.min(x[:, 0])), float(np.max(x[:, 0]))
    xc, zc = 0.5 * (x0 + x1), 0.5 * float(x[0, 2])
    d = max(2.9, 0.75 * (x1 - x0))
    return {"target": [xc, 0.0, zc], "position": [xc + 0.2 * d, -d, zc + 0.2 * d]}


def write_motion_scene(path: Path, model: str, t, q, fps: int = 25, label: str = "gait") -> int:
    """scene.html of a motion of ``urdf/<model>.urdf`` (its URDF visuals) via :func:`p2us_pin.scene.scene_html`,
    with the hip trace and the ground; returns the size in bytes."""
    from ...core.loading import load_robot
    from ...core.scene import scene_html
    robot = load_robot(model)
    q = np.asarray(q, float)
    if q.shape[1] != robot.model.nq:
        raise ConfigError(f"scene: configurations have {q.shape[1]} coordinates, {model}.urdf has {robot.model.nq}")
    x = hip_trace(robot.model, q, model)
    html = scene_html(robot, {label: MotionLog(t, q, x)}, {"ground": ground_extra(x), "view": side_view(x)}, fps=fps)
    Path(path).write_text(html)
    return len(html.encode())


def write_gait_scene(path: Path, tr, model: str, steps: int = 1, fps: int = 25) -> int:
    """scene.html of ``steps`` repeated steps of the optimised gait (see :func:`gait_motion`)."""
    t, q = gait_motion(tr, model, steps)
    return write_motion_scene(path, model, t, q, fps, label="gait")
