"""A ``walker_walk`` config run: the robots, the walk, the push search, the outputs.

:func:`walk_from_config` builds the plant and the controller's robots (two instances of walker.urdf),
walks the gait and, with ``[push] max_impulse_Ns > 0``, bisects the recovered push;
:func:`write_walk_outputs` writes ``metrics.json``, ``walk.png``, ``scene.html`` and the solved gait's files
under ``gait/``.
"""
from __future__ import annotations

import json
import tempfile
from pathlib import Path

from ...core.results import jsonable
from .models import walker_robot
from .push import push_search
from .walk import WalkSettings, simulate_walk


def gait_trajectory(cfg) -> tuple[list, dict]:
    """(trajectory, gait files): ``walk.trajectory`` when given, else the gait of ``walk.gait_config`` solved
    here (its output files, to be written under ``gait/``)."""
    from .optimize import optimize_gait
    from .trajectory_io import load_trajectory

    if cfg.walk.trajectory:
        return load_trajectory(Path(cfg.walk.trajectory)), {}
    with tempfile.TemporaryDirectory() as td:
        optimize_gait(cfg.walk.gait_config, Path(td))
        tr = load_trajectory(Path(td) / "trajectory.npz")
        return tr, {f.name: f.read_bytes() for f in Path(td).iterdir() if f.is_file()}


def settings_of(cfg) -> WalkSettings:
    w, c = cfg.walk, cfg.control
    return WalkSettings(steps=w.steps, mu=w.mu, dt=w.dt, kp=c.kp, kd=c.kd, w_pitch=c.w_pitch)


def walk_from_config(cfg, tr) -> tuple[dict, dict]:
    """(metrics, log) of a validated ``walker_walk`` config on the gait ``tr``; the log holds the records
    (t, q, tau, forces) of the walk when plots or a scene are asked for."""
    s = settings_of(cfg)
    plant, ctrl = walker_robot(), walker_robot()
    record = cfg.outputs.plots or cfg.outputs.scene
    res = simulate_walk(tr, plant, ctrl, s, record=record)
    log = res.pop("_log", None)
    res.pop("_touchdowns", None)
    p = cfg.push
    if p.max_impulse_Ns > 0 and not res["fell"] and not res["failure"]:
        res["push"] = push_search(tr, plant, ctrl, s, p.after_steps, p.duration_s, p.max_impulse_Ns, p.bisection_iters)
    return jsonable(res), {"records": log}


def write_walk_outputs(out: Path, cfg, metrics: dict, log: dict | None, gait_files: dict | None = None) -> None:
    """``metrics.json``, ``walk.png``, ``scene.html`` and the solved gait's files under ``gait/``."""
    from .plots import plot_walk
    from .scenes import write_walk_scene

    out = Path(out)
    (out / "metrics.json").write_text(json.dumps(jsonable(metrics), indent=2))
    if gait_files:
        (out / "gait").mkdir(exist_ok=True)
        for name, data in gait_files.items():
            (out / "gait" / name).write_bytes(data)
    recs = (log or {}).get("records")
    if recs and cfg.outputs.plots:
        plot_walk(out, recs, cfg.walk.mu)
    if recs and cfg.outputs.scene:
        write_walk_scene(out / "scene.html", recs, cfg.outputs.scene_fps)
