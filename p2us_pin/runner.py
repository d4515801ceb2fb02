"""Run a scenario: config -> robot, plant, reference, controllers, disturbance -> simulations ->
metrics, paper comparison and the results folder. :func:`run` is ``p2us-pin run`` as a function.

Pipeline (building blocks from :mod:`controllers.registry`, :mod:`p2us_pin.planning`,
:mod:`p2us_pin.trajectory`, :mod:`p2us_pin.disturbances`, :mod:`p2us_pin.uncertainty`,
:mod:`p2us_pin.study`, :mod:`p2us_pin.paper`):

1. nominal model = the URDF (the controllers' model); plant = nominal x ``robot.plant_scale`` factors,
   then x U[1-X, 1+X] per body with X = ``robot.uncertainty`` (seed ``robot.uncertainty_seed``);
2. reference: Harmony-Search planned spline (``kind = "hsa"``) or the explicit spline, mapped to
   actuator space on the nominal model;
3. every controller runs on the same plant, reference and disturbance; a ``[study]`` repeats the
   comparison for each uncertainty level and seed;
4. outputs as described in :mod:`p2us_pin.results`.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from .config import ScenarioConfig, dumps_toml, load_config, read_toml, scenario_kind, validate_config
from .errors import ConfigError, P2usError, SimulationDiverged
from .results import Results, safe_label, write_json, write_timeseries


def _need(module: str, what: str):
    """Import a building block lazily; a missing one is a clear error, not a traceback."""
    import importlib

    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name and (exc.name == module or module.startswith(exc.name + ".") or exc.name.startswith(module)):
            raise P2usError(f"{what} is not available: module {module} is missing") from None
        raise


@contextlib.contextmanager
def busy(desc: str, enabled: bool = True):
    """A tqdm line with the elapsed time for a step without its own progress (planning, export)."""
    if not enabled:
        yield
        return
    from tqdm import tqdm

    bar = tqdm(desc=desc, total=None, bar_format="{desc}: {elapsed}", leave=False)
    stop = threading.Event()

    def tick():
        while not stop.wait(0.5):
            bar.refresh()

    th = threading.Thread(target=tick, daemon=True)
    th.start()
    try:
        yield
    finally:
        stop.set()
        th.join()
        bar.close()


# ---------------------------------------------------------------------------------------------
# building the pieces
# ---------------------------------------------------------------------------------------------
def coerce_config(config_or_path: Any) -> ScenarioConfig:
    """A :class:`ScenarioConfig` from a path, a bundled name, a dict or a ScenarioConfig."""
    if isinstance(config_or_path, ScenarioConfig):
        return config_or_path
    if isinstance(config_or_path, dict):
        return validate_config(config_or_path)
    return load_config(config_or_path)


def build_robots(cfg: ScenarioConfig):
    """(nominal, plant, factors): the controllers' model, the simulated plant and its per-body
    inertia factors relative to the nominal (ones when the plant is exact)."""
    from .robot import load_robot

    nominal = load_robot(cfg.robot.urdf)
    plant = nominal
    factors = np.ones(nominal.model.njoints - 1)
    if cfg.robot.plant_scale:
        names = set(nominal.body_names())
        for k in cfg.robot.plant_scale:
            try:
                idx = nominal.body_index(k)
            except Exception:
                from .config import _did_you_mean

                raise ConfigError(f"robot.plant_scale.{k}: no link or joint of that name in {nominal.name}"
                                  f"{_did_you_mean(k, names)}") from None
            factors[idx - 1] *= float(cfg.robot.plant_scale[k])
        plant = nominal.scaled(factors)
    if cfg.robot.uncertainty > 0:
        unc = _need("p2us_pin.uncertainty", "parameter uncertainty")
        plant, f = unc.perturbed_plant(plant, cfg.robot.uncertainty, cfg.robot.uncertainty_seed)
        factors = factors * np.asarray(f, float)
    return nominal, plant, factors


def build_trajectory(cfg: ScenarioConfig, nominal, progress: bool = False):
    """(trajectory, plan summary dict) for the ``[reference]`` table (:func:`p2us_pin.planning.plan_reference`:
    Harmony Search for ``kind = "hsa"``, the explicit spline checked for ``kind = "spline"``)."""
    ref = cfg.reference
    planning = _need("p2us_pin.planning", "trajectory planning")
    ref_cfg = ref.model_dump(mode="python")
    if ref_cfg["hsa"].get("bandwidth_min") is None:
        ref_cfg["hsa"].pop("bandwidth_min")
    ref_cfg.pop("file", None)
    label = f"planning (Harmony Search, {ref.hsa.iterations} iterations)" if ref.kind == "hsa" else "checking the spline"
    with busy(label, progress):
        res = planning.plan_reference(nominal, ref_cfg,
                                      int(ref.hsa.seed if ref.hsa.seed is not None else cfg.scenario.seed))
    summary = {
        "kind": ref.kind, "cost": float(res.cost), "length": float(res.length), "collision": float(res.collision),
        "wall_s": float(res.wall_s), "seed": getattr(res, "seed", ref.hsa.seed),
        "feasible": bool(getattr(res, "feasible", True)), "clearance": float(getattr(res, "clearance", float("inf"))),
        "evaluations": int(getattr(res, "evaluations", 0)),
        "points": np.asarray(res.trajectory.points, float).tolist(),
        "times": np.asarray(res.trajectory.times, float).tolist(),
    }
    return res.trajectory, summary


def build_controllers(cfg: ScenarioConfig, na: int) -> dict:
    """``{label: Controller}``; a bad gain value becomes a ConfigError naming its key path."""
    reg = _need("controllers.registry", "the controller registry")
    out = {}
    for i, c in enumerate(cfg.controllers):
        try:
            out[c.display] = reg.make_controller(c.name, dict(c.gains), na)
        except (ValueError, TypeError, KeyError) as exc:
            msg = str(exc).strip("'\"")
            raise ConfigError(f"controllers[{i}].gains: {msg}") from None
    return out


def build_disturbance(cfg: ScenarioConfig, na: int):
    if cfg.disturbance.kind == "none":
        return None
    d = cfg.disturbance
    for key in ("amplitude", "omega", "phase"):
        if len(getattr(d, key)) != na:
            raise ConfigError(f"disturbance.{key} = {getattr(d, key)}: need {na} values (one per actuator)")
    mod = _need("p2us_pin.disturbances", "disturbances")
    try:
        return mod.make_disturbance(d.model_dump(mode="python"), na)
    except ValueError as exc:
        raise ConfigError(f"disturbance: {exc}") from None


def sim_dict(cfg: ScenarioConfig) -> dict:
    s = cfg.simulation
    return {"duration": s.duration, "dt": s.dt, "control_dt": s.control_dt, "integrator": s.integrator}


def _check_reference(cfg: ScenarioConfig, nominal) -> None:
    if nominal.nx != 3:
        raise ConfigError(f"reference: task-space references are 3-D positions; robot '{nominal.name}' has a "
                          f"{nominal.nx}-D task space")
    start = np.asarray(cfg.reference.start, float)
    try:
        nominal.inverse_kinematics(start)
    except P2usError as exc:
        raise ConfigError(f"reference.start = {cfg.reference.start}: {exc}") from None


# ---------------------------------------------------------------------------------------------
# running
# ---------------------------------------------------------------------------------------------
def _comparison(plant, nominal, controllers, ref_fn, dist, sim, progress):
    study = _need("p2us_pin.study", "the controller comparison")
    return study.run_comparison(plant, nominal, controllers, ref_fn, dist, sim, progress=progress)


def _sweep(cfg: ScenarioConfig, nominal, base_plant, ref_fn, dist, progress: bool) -> dict:
    """Repeat the comparison for every (level, seed) on the same reference.

    Returns the shape of :func:`p2us_pin.study.uncertainty_sweep`: ``{"kind", "levels", "seeds",
    "controllers": {label: {"std": [mean over seeds per level], "std_all": [[per seed] per level],
    "rms": [...], "rms_all": [...], "failures": [...]}}}``.
    """
    unc = _need("p2us_pin.uncertainty", "parameter uncertainty")
    st = cfg.study
    out = {"kind": st.kind, "levels": [float(x) for x in st.levels], "seeds": [int(s) for s in st.seeds],
           "controllers": {}}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(st.levels) * len(st.seeds), desc="uncertainty sweep", unit="run", leave=False)
    for lv in st.levels:
        per: dict[str, dict] = {}
        for sd in st.seeds:
            plant, _ = unc.perturbed_plant(base_plant, lv, sd)
            ctrls = build_controllers(cfg, nominal.na)
            res = _comparison(plant, nominal, ctrls, ref_fn, dist, sim_dict(cfg), False)
            for lab, (_, m) in res.items():
                d = per.setdefault(lab, {"std": [], "rms": [], "fail": []})
                d["std"].append(float(m["std"]))
                d["rms"].append(float(m["rms"]))
                if m.get("failure"):
                    d["fail"].append(f"level {lv}, seed {sd}: {m['failure']}")
            if bar is not None:
                bar.update(1)
        for lab, d in per.items():
            c = out["controllers"].setdefault(lab, {"std": [], "std_all": [], "rms": [], "rms_all": [],
                                                    "failures": []})
            c["std"].append(float(np.mean(d["std"])))
            c["std_all"].append(d["std"])
            c["rms"].append(float(np.mean(d["rms"])))
            c["rms_all"].append(d["rms"])
            c["failures"] += d["fail"]
    if bar is not None:
        bar.close()
    return out


def default_out(cfg: ScenarioConfig) -> Path:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    parent = Path(cfg.outputs.dir)
    if not parent.is_absolute():
        parent = Path.cwd() / parent
    out = parent / f"{cfg.scenario.name}-{stamp}"
    k = 1
    while out.exists():
        out = parent / f"{cfg.scenario.name}-{stamp}-{k}"
        k += 1
    return out


def execute(cfg: ScenarioConfig, out: str | os.PathLike | None = None, *, write: bool = True,
            progress: bool = False) -> Results:
    """Run a validated scenario. With ``write`` the results folder ``out`` is filled (default
    ``<outputs.dir>/<scenario>-<timestamp>``). Diverged runs are kept (partial logs, metrics on them)
    and recorded under ``metrics["runs"][label]["failure"]``; :func:`run` turns them into an error
    after everything is written."""
    t_start = time.perf_counter()
    nominal, plant, factors = build_robots(cfg)
    _check_reference(cfg, nominal)
    controllers = build_controllers(cfg, nominal.na)
    dist = build_disturbance(cfg, nominal.na)
    traj, plan = build_trajectory(cfg, nominal, progress=progress)
    tr = _need("p2us_pin.trajectory", "the actuated reference")
    ref_fn = tr.actuated_reference(nominal, traj, dt=cfg.simulation.dt, duration=cfg.simulation.duration)

    res = _comparison(plant, nominal, controllers, ref_fn, dist, sim_dict(cfg), progress)
    logs = {lab: lg for lab, (lg, _) in res.items()}
    metrics_by = {lab: {k: v for k, v in m.items() if k != "failure"} for lab, (_, m) in res.items()}
    runs = {}
    for lab, (lg, m) in res.items():
        fail = m.get("failure") or lg.meta.get("failure")
        runs[lab] = {"file": f"timeseries_{safe_label(lab)}.{cfg.outputs.timeseries}",
                     "wall_s": float(lg.wall_s), "meta": dict(lg.meta), "failure": fail}
    sweep = (_sweep(cfg, nominal, build_robots_exact(cfg, nominal), ref_fn, dist, progress)
             if cfg.study is not None else None)

    paper = _need("p2us_pin.paper", "the paper comparison")
    rows = paper.paper_table(cfg.scenario.name, metrics_by, sweep)
    table = paper.format_table(rows) if rows else format_metrics(metrics_by)
    metrics = {"scenario": cfg.scenario.name, "seed": cfg.scenario.seed, "controllers": metrics_by,
               "paper_comparison": rows, "runs": runs,
               "plant": {"uncertainty": cfg.robot.uncertainty, "uncertainty_seed": cfg.robot.uncertainty_seed,
                         "inertia_factors": np.asarray(factors, float).tolist()},
               "plan": plan, "wall_s": None}
    if sweep is not None:
        metrics["sweep"] = sweep
    results = Results(config=cfg.to_dict(), metrics=metrics, logs=logs, out=None, table=table, robot=nominal,
                      extras=scene_extras(cfg, traj, plan))
    metrics["wall_s"] = time.perf_counter() - t_start
    if write:
        out = Path(out) if out is not None else default_out(cfg)
        write_results(results, cfg, out, nominal, progress=progress)
    return results


def build_robots_exact(cfg: ScenarioConfig, nominal):
    """The plant before random uncertainty (plant_scale only): the base of an uncertainty sweep."""
    if not cfg.robot.plant_scale:
        return nominal  # the sweep perturbs a copy
    f = np.ones(nominal.model.njoints - 1)
    for k, v in cfg.robot.plant_scale.items():
        f[nominal.body_index(k) - 1] *= float(v)
    return nominal.scaled(f)


def scene_extras(cfg: ScenarioConfig, traj, plan) -> dict:
    """Reference path samples and obstacles, for plots and the 3-D scene."""
    n = max(50, int(cfg.reference.duration * 50))
    ts = np.linspace(0.0, cfg.reference.duration, n)
    path = np.array([np.asarray(traj.x(t), float).reshape(-1) for t in ts])
    return {"reference": path, "reference_t": ts,
            "obstacles": [o.model_dump() for o in cfg.reference.obstacles],
            "dims": cfg.reference.dims, "title": cfg.scenario.description or cfg.scenario.name,
            "points": None if plan is None else np.asarray(plan["points"], float)}


def format_metrics(metrics_by: dict[str, dict]) -> str:
    """A plain table of the main metrics per controller (used when there is no paper row)."""
    keys = ["rms", "itae", "iase", "itase", "std", "max", "rms_force", "peak_force"]
    keys = [k for k in keys if any(k in m for m in metrics_by.values())]
    head = f"{'controller':<12}" + "".join(f"{k:>13}" for k in keys)
    lines = [head, "-" * len(head)]
    for lab, m in metrics_by.items():
        lines.append(f"{lab:<12}" + "".join(f"{float(m.get(k, np.nan)):>13.5g}" for k in keys))
    return "\n".join(lines)


def write_results(results: Results, cfg: ScenarioConfig, out: Path, robot, progress: bool = False) -> Path:
    """Fill ``out`` with config.toml, metrics.json, the time series, plots, scene.html and report.md."""
    out.mkdir(parents=True, exist_ok=True)
    from .report import assumptions

    header = (f"Resolved configuration of scenario '{cfg.scenario.name}' (every default and seed written out).\n"
              f"Source: {cfg.source or '<dict>'}")
    asm = assumptions(cfg.source)
    if asm:
        header += "\nAssumptions of the source file:\n" + "\n".join(f"  {a.replace('`', '')}" for a in asm)
    (out / "config.toml").write_text(dumps_toml(cfg.to_dict(), header=header))
    for lab, lg in results.logs.items():
        write_timeseries(out, lab, lg, cfg.outputs.timeseries)
    (out / "table.txt").write_text(results.table + "\n")
    extras = results.extras
    if cfg.outputs.plots:
        from . import plots

        with busy("writing plots", progress):
            plots.write_plots(out, results.logs, extras, robot=robot, sweep=results.metrics.get("sweep"))
    if cfg.outputs.scene:
        from .scene import scene_html

        with busy("writing scene.html", progress):
            html = scene_html(robot, results.logs, extras, fps=cfg.outputs.scene_fps)
        (out / "scene.html").write_text(html)
    write_json(out / "metrics.json", results.metrics)
    if cfg.outputs.report:
        from .report import write_report

        write_report(out, results, cfg)
    results.out = out
    results.files = sorted(p.name for p in out.iterdir() if p.is_file())
    return out


def run(config_or_path: Any, out: str | os.PathLike | None = None, *, progress: bool = False):
    """Run a scenario and write its results folder; returns :class:`~p2us_pin.results.Results`.

    ``config_or_path``: a TOML path, a bundled config name (e.g. ``"p2us_maneuver1"``), a dict of
    tables or a :class:`~p2us_pin.config.ScenarioConfig`. ``out``: the folder (default
    ``<outputs.dir>/<scenario>-<timestamp>``). A ``[scenario] kind = "walker_walk"`` file is handed to
    :func:`p2us_pin.walker.run_walk` (its dict is returned).

    Raises :class:`~p2us_pin.errors.SimulationDiverged` after writing everything if a run diverged
    (``exc.results`` holds the Results with the partial logs).
    """
    if not isinstance(config_or_path, (ScenarioConfig, dict)):
        from .config import bundled_config_path

        p = Path(config_or_path)
        if not p.is_file() and bundled_config_path(str(config_or_path)) is not None:
            p = bundled_config_path(str(config_or_path))
        raw = read_toml(p)
        if scenario_kind(raw) == "walker_walk":
            return run_walker(p, out)
        cfg = validate_config(raw, source=p)
    else:
        cfg = coerce_config(config_or_path)
    results = execute(cfg, out, write=True, progress=progress)
    if results.failures:
        lab, msg = next(iter(results.failures.items()))
        msg = msg[len(lab) + 2:] if msg.startswith(f"{lab}: ") else msg
        exc = SimulationDiverged(f"controller '{lab}': {msg} (partial logs saved in {results.out})",
                                 results.logs.get(lab))
        exc.results = results  # type: ignore[attr-defined]
        raise exc
    return results


def _walker_module():
    try:
        import importlib

        return importlib.import_module("p2us_pin.walker")
    except ModuleNotFoundError:
        raise P2usError("the walker module (p2us_pin.walker) is not available in this installation") from None


def run_walker(config_path: Path, out=None) -> dict:
    """``kind = "walker_walk"`` scenarios: :func:`p2us_pin.walker.run_walk`."""
    mod = _walker_module()
    fn = getattr(mod, "run_walk", None)
    if fn is None:
        raise P2usError("p2us_pin.walker.run_walk is not available yet: walking scenarios cannot run")
    return _call_walker(fn, "run_walk", config_path, out)


def _call_walker(fn, name, config_path, out):
    try:
        return fn(str(config_path), None if out is None else str(out))
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.startswith("p2us_pin.walker"):
            raise P2usError(f"p2us_pin.walker.{name} is not available in this installation (module {exc.name} "
                            "is missing)") from None
        raise


def optimize_gait(config_path, out=None) -> dict:
    """``p2us-pin optimize-gait``: :func:`p2us_pin.walker.optimize_gait`."""
    mod = _walker_module()
    fn = getattr(mod, "optimize_gait", None)
    if fn is None:
        raise P2usError("p2us_pin.walker.optimize_gait is not available yet")
    p = Path(config_path)
    if not p.is_file():
        raise ConfigError(f"config file not found: {config_path}")
    return _call_walker(fn, "optimize_gait", p, out)
