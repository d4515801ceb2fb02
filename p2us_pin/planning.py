"""Obstacle-avoiding reference planning: cubic spline through Harmony-Search accuracy points (eq. 46-51).

Decision variables: ``n_points`` accuracy points P_1..P_n (x, y for ``dims = 2`` in the plane
z = start[2]; x, y, z for ``dims = 3``) at equal times between the fixed start P_0 (t = 0) and goal
P_f (t = duration); the path is :class:`~p2us_pin.trajectory.TaskTrajectory` (clamped cubic spline).

Objective (paper): alpha C + beta L, L the polyline length of ``n_samples`` spline samples [m],
C = sum_k mean_j max(1 - d_jk / (R_k + margin), 0) with d_jk the distance of sample j to
obstacle k (circle centre in the plane for dims 2, sphere centre for dims 3).
Feasibility (our addition, so the result is usable): a harmony whose samples come within
R_k + margin of an obstacle, or whose accuracy points or samples fail
:func:`p2us_pin.robot.workspace_check` (reachable, inside the actuator limits, condition number of
dIK/dx below ``cond_max``), gets a penalty of ``PENALTY`` (+ its objective). The final trajectory is
re-checked on ``n_check`` samples.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError, UnreachableError
from .harmony import harmony_search
from .robot import workspace_check
from .trajectory import TaskTrajectory

PENALTY = 100.0
HSA_DEFAULTS = {"hms": 30, "hmcr": 0.9, "par": 0.3, "bandwidth": 0.01, "bandwidth_min": None,
                "iterations": 3000, "seed": None}


@dataclass
class PlanResult:
    trajectory: TaskTrajectory
    cost: float  # alpha C + beta L of the result (no penalty when feasible)
    length: float  # m, polyline length on n_check samples
    collision: float  # C on n_check samples (0 = margin kept everywhere)
    wall_s: float
    obstacles: list
    history: np.ndarray  # best penalised objective per HSA iteration
    feasible: bool = True
    clearance: float = float("inf")  # min over samples and obstacles of d - (R + margin) [m]
    seed: int | None = None
    evaluations: int = 0
    info: dict = field(default_factory=dict)


def _obstacles(cfg):
    obs = []
    for i, o in enumerate(cfg.get("obstacles", [])):
        c = np.asarray(o["center"], float)
        r = float(o["radius"])
        if c.shape != (3,) or r <= 0:
            raise ConfigError(f"reference.obstacles[{i}]: need center = [x, y, z] (m) and radius > 0")
        obs.append((c, r))
    return obs


def obstacle_terms(X: np.ndarray, obstacles, margin: float, dims: int):
    """(C, clearance): the paper's collision measure and min_k,j d_jk - (R_k + margin) for samples X (n, 3)."""
    if not obstacles:
        return 0.0, float("inf")
    C = np.array([o[0] for o in obstacles])
    R = np.array([o[1] for o in obstacles]) + margin
    D = X[:, None, :dims] - C[None, :, :dims]
    d = np.linalg.norm(D, axis=2)  # (n, K)
    delta = np.maximum(1.0 - d / R, 0.0)
    return float(delta.mean(axis=0).sum()), float((d - R).min())


def path_length(X: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(X, axis=0), axis=1).sum())


def plan_reference(robot, ref_cfg: dict, seed: int = 0) -> "PlanResult":
    """Plan the reference of a [reference] table (kind "hsa" or "spline"); see the module doc."""
    t_start = time.perf_counter()
    kind = str(ref_cfg.get("kind", "hsa")).lower()
    start = np.asarray(ref_cfg["start"], float)
    goal = np.asarray(ref_cfg["goal"], float)
    T = float(ref_cfg.get("duration", 10.0))
    dims = int(ref_cfg.get("dims", 2))
    margin = float(ref_cfg.get("margin", 0.0))
    alpha, beta = float(ref_cfg.get("alpha", 1.0)), float(ref_cfg.get("beta", 1.0))
    n_samples = int(ref_cfg.get("n_samples", 200))
    n_check = int(ref_cfg.get("n_check", 2001))
    cond_max = float(ref_cfg.get("cond_max", 50.0))
    if dims not in (2, 3):
        raise ConfigError(f"reference.dims = {dims}: use 2 (horizontal plane) or 3")
    if dims == 2 and abs(start[2] - goal[2]) > 1e-12:
        raise ConfigError("reference.dims = 2 needs start and goal at the same height (the plane z = start[2])")
    obstacles = _obstacles(ref_cfg)
    ends = workspace_check(robot, np.vstack([start, goal]), cond_max=cond_max)
    if not ends.ok.all():
        i = int(np.argmin(ends.ok))
        raise UnreachableError(f"reference {'start' if i == 0 else 'goal'} {np.vstack([start, goal])[i].tolist()} m: {ends.reason[i]}")

    if kind == "spline":
        P = np.asarray(ref_cfg["points"], float)
        times = np.asarray(ref_cfg.get("times", np.linspace(0, T, len(P))), float)
        traj = TaskTrajectory(P, times)
        return _finish(robot, traj, obstacles, margin, dims, alpha, beta, n_check, cond_max, np.zeros(1),
                       time.perf_counter() - t_start, None, 0)
    if kind != "hsa":
        raise ConfigError(f"reference.kind = '{kind}': use 'hsa' or 'spline'")

    n = int(ref_cfg.get("n_points", 3))
    hsa = {**HSA_DEFAULTS, **ref_cfg.get("hsa", {})}
    hseed = int(seed if hsa["seed"] is None else hsa["seed"])
    times = np.linspace(0.0, T, n + 2)
    ts = np.linspace(0.0, T, n_samples)
    # search box: start, goal and obstacles, padded
    pad = float(ref_cfg.get("box_pad", 0.03))
    pts = [start, goal] + [c + s * (r + margin) * np.eye(3)[k] for c, r in obstacles for k in range(3) for s in (-1, 1)]
    pts = np.array(pts)
    lo3, hi3 = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    lo, hi = np.tile(lo3[:dims], n), np.tile(hi3[:dims], n)

    def full_points(h):
        P = h.reshape(n, dims)
        if dims == 2:
            P = np.column_stack([P, np.full(n, start[2])])
        return np.vstack([start, P, goal])

    def objective(h, worst=np.inf):
        P = full_points(h)
        X = TaskTrajectory(P, times).x(ts)
        Cc, clear = obstacle_terms(X, obstacles, margin, dims)
        cost = alpha * Cc + beta * path_length(X)
        if clear < 0:
            return cost + PENALTY
        if cost >= worst:
            return cost  # rejected anyway: skip the workspace check
        if not workspace_check(robot, np.vstack([P, X]), cond_max=cond_max).ok.all():
            return cost + PENALTY
        return cost

    # half of the initial memory near the straight line (jittered), half uniform in the box
    rng = np.random.default_rng(hseed + 1)
    line = np.array([start + (goal - start) * s for s in times[1:-1] / T])[:, :dims].ravel()
    init = line + rng.normal(0.0, 0.02, (int(hsa["hms"]) // 2, n * dims))
    res = harmony_search(objective, lo, hi, hms=int(hsa["hms"]), hmcr=float(hsa["hmcr"]), par=float(hsa["par"]),
                         bandwidth=float(hsa["bandwidth"]),
                         bandwidth_min=None if hsa["bandwidth_min"] is None else float(hsa["bandwidth_min"]),
                         iterations=int(hsa["iterations"]), seed=hseed, init=init, bounded=True)
    traj = TaskTrajectory(full_points(res.x), times)
    return _finish(robot, traj, obstacles, margin, dims, alpha, beta, n_check, cond_max, res.history,
                   time.perf_counter() - t_start, hseed, res.evaluations)


def _finish(robot, traj, obstacles, margin, dims, alpha, beta, n_check, cond_max, history, wall, seed, evals):
    X = traj.sample(n_check)[1]
    Cc, clear = obstacle_terms(X, obstacles, margin, dims)
    L = path_length(X)
    ws = workspace_check(robot, np.vstack([traj.points, X]), cond_max=cond_max)
    feasible = bool(clear >= 0 and ws.ok.all())
    info = {"max_cond": float(np.max(ws.cond)), "workspace_ok": bool(ws.ok.all())}
    if not ws.ok.all():
        i = int(np.argmin(ws.ok))
        info["workspace_failure"] = f"{np.vstack([traj.points, X])[i].round(5).tolist()}: {ws.reason[i]}"
    obs = [{"center": c.tolist(), "radius": r} for c, r in obstacles]
    return PlanResult(traj, alpha * Cc + beta * L, L, Cc, wall, obs, np.asarray(history), feasible, clear, seed,
                      evals, info)
