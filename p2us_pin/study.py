"""Controller comparisons on one plant, reference and disturbance (the paper's studies).

:func:`run_comparison` simulates each controller from the reference's initial state on the same
plant; :func:`build_scenario` assembles plant, nominal model, planned reference, disturbance and
controllers from a parsed scenario TOML (the dict of ``tomllib.load``), and
:func:`uncertainty_sweep` repeats the comparison over uncertainty levels and seeds (Table 4).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import SimulationDiverged
from .metrics import tracking_metrics
from .simulate import simulate

SIM_DEFAULTS = {"duration": 10.0, "dt": 1e-3, "control_dt": 1e-3, "integrator": "rk4"}


def run_comparison(plant, nominal, controllers: dict, reference_fn, disturbance, sim: dict,
                   progress: bool = False) -> dict:
    """{label: (SimulationLog, metrics)} for every controller, same plant/reference/disturbance.

    The plant starts at rest on the reference (qa = reference(0).qa, assembled on the plant).
    A diverged run keeps its partial log; its metrics are computed on it and carry "failure"
    (the one-line message naming the time and the cause).
    """
    s = {**SIM_DEFAULTS, **(sim or {})}
    unknown = set(s) - set(SIM_DEFAULTS) - {"residual_tol"}
    if unknown:
        raise ValueError(f"unknown simulation settings {sorted(unknown)}; allowed: {sorted(SIM_DEFAULTS)}")
    r0 = reference_fn(0.0)
    q0 = plant.assemble(np.asarray(r0.qa, float))
    v0 = plant.velocity_from_actuated(q0, np.asarray(r0.va, float))
    out = {}
    for label, ctrl in controllers.items():
        if hasattr(ctrl, "reset"):
            ctrl.reset()
        kw = {"residual_tol": s["residual_tol"]} if "residual_tol" in s else {}
        try:
            log = simulate(plant, ctrl, float(s["duration"]), float(s["dt"]), q0, v0,
                           control_dt=float(s["control_dt"]), nominal=nominal, reference=reference_fn,
                           disturbance=disturbance, integrator=s["integrator"], progress=progress,
                           label=str(label), **kw)
            failure = None
        except SimulationDiverged as exc:
            log, failure = exc.log, str(exc)
        m = tracking_metrics(log)
        if failure is not None:
            m["failure"] = f"{label}: {failure}"
        if hasattr(ctrl, "params"):
            log.meta["controller"] = {"name": getattr(ctrl, "name", str(label)), "gains": ctrl.params()}
        out[label] = (log, m)
    return out


@dataclass
class Scenario:
    """Everything one comparison needs, built from a scenario dict."""

    name: str
    nominal: object
    plant: object
    factors: np.ndarray
    plan: object
    reference: object
    disturbance: object
    controllers: dict
    sim: dict
    cfg: dict = field(default_factory=dict)


def make_controllers(cfg: dict, na: int) -> dict:
    """{label: Controller} from the [[controllers]] list."""
    from controllers.registry import make_controller

    out = {}
    for c in cfg.get("controllers", []):
        out[c.get("label", c["name"])] = make_controller(c["name"], c.get("gains", {}), na)
    return out


def build_scenario(cfg: dict, uncertainty: float | None = None, uncertainty_seed: int | None = None,
                   duration: float | None = None, plan=None) -> Scenario:
    """Assemble a :class:`Scenario` from a parsed TOML dict (overrides for sweeps and short runs).

    ``plan``: reuse a :class:`p2us_pin.planning.PlanResult` (the reference does not depend on the plant).
    """
    from .disturbances import make_disturbance
    from .planning import plan_reference
    from .robot import load_robot
    from .trajectory import actuated_reference
    from .uncertainty import perturbed_plant

    rcfg = cfg["robot"]
    nominal = load_robot(rcfg["urdf"])
    level = rcfg.get("uncertainty", 0.0) if uncertainty is None else uncertainty
    useed = rcfg.get("uncertainty_seed", 0) if uncertainty_seed is None else uncertainty_seed
    plant, factors = perturbed_plant(nominal, level, useed)
    seed = int(cfg.get("scenario", {}).get("seed", 0))
    if plan is None:
        plan = plan_reference(nominal, cfg["reference"], seed)
    sim = {**SIM_DEFAULTS, **cfg.get("simulation", {})}
    if duration is not None:
        sim["duration"] = float(duration)
    ref = actuated_reference(nominal, plan.trajectory, dt=sim["dt"], duration=sim["duration"])
    dist = make_disturbance(cfg.get("disturbance"), nominal.na)
    ctrls = make_controllers(cfg, nominal.na)
    return Scenario(cfg.get("scenario", {}).get("name", "scenario"), nominal, plant, factors, plan, ref, dist,
                    ctrls, sim, cfg)


def run_scenario(sc: Scenario, progress: bool = False) -> dict:
    """run_comparison on a built :class:`Scenario`."""
    return run_comparison(sc.plant, sc.nominal, sc.controllers, sc.reference, sc.disturbance, sc.sim, progress)


def uncertainty_sweep(cfg: dict, levels, seeds, duration: float | None = None, progress: bool = False) -> dict:
    """Repeat the comparison for each uncertainty level and plant seed (same planned reference).

    Returns {"levels": [...], "seeds": [...], "controllers": {label: {"std": [mean over seeds per
    level], "std_all": [[per seed] per level], "rms": [...], "rms_all": [...], "failures": [...]}}}.
    """
    base = build_scenario(cfg, uncertainty=0.0, duration=duration)
    out = {"levels": [float(x) for x in levels], "seeds": [int(s) for s in seeds], "controllers": {}}
    for lvl in levels:
        per = {}
        for sd in seeds:
            sc = build_scenario(cfg, uncertainty=lvl, uncertainty_seed=sd, duration=duration, plan=base.plan)
            res = run_scenario(sc, progress)
            for label, (_, m) in res.items():
                d = per.setdefault(label, {"std": [], "rms": [], "fail": []})
                d["std"].append(m["std"])
                d["rms"].append(m["rms"])
                if "failure" in m:
                    d["fail"].append(m["failure"])
        for label, d in per.items():
            c = out["controllers"].setdefault(label, {"std": [], "std_all": [], "rms": [], "rms_all": [], "failures": []})
            c["std"].append(float(np.mean(d["std"])))
            c["std_all"].append([float(x) for x in d["std"]])
            c["rms"].append(float(np.mean(d["rms"])))
            c["rms_all"].append([float(x) for x in d["rms"]])
            c["failures"] += d["fail"]
    return out
