"""One results layout for every family: config.toml (every default written, gains included, seeds),
metrics.json (kind, family, units, provenance, diverged), time series, report.md; ``pp.run`` returns
``Results`` whatever the kind; a re-run of the written config.toml reproduces the metrics."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

import p2us_pin as pp
from p2us_pin.api import load_config

REQUIRED = {"config.toml", "metrics.json", "report.md"}

SHORT = {
    "scenario": {"name": "layout", "seed": 3},
    "robot": {"urdf": "p2us"},
    "controllers": [{"name": "PD", "gains": {"kp": 1500.0}}],
    "reference": {"kind": "spline", "points": [[-0.03, -0.02, -0.30], [0.03, 0.02, -0.30]], "duration": 0.2,
                  "margin": 0.0},
    "simulation": {"duration": 0.2},
    "outputs": {"plots": False, "scene": False},
}


def check_layout(res, kind: str, family: str):
    assert isinstance(res, pp.Results)
    names = {p.name for p in res.out.iterdir()}
    assert REQUIRED <= names, names
    assert any(n.startswith("timeseries_") or n == "trajectory.npz" for n in names), names
    m = json.loads((res.out / "metrics.json").read_text())
    assert m["kind"] == kind and m["family"] == family
    assert m["provenance"]["version"] and m["provenance"]["platform"]
    assert isinstance(m["units"], dict) and m["units"]
    assert isinstance(m["diverged"], list)
    conf = tomllib.loads((res.out / "config.toml").read_text())
    assert conf["scenario"]["kind"] == kind and "seed" in conf["scenario"] or "solver" in conf
    return m, conf


def test_tracking_layout_and_config_round_trip(tmp_path):
    res = pp.run(SHORT, out=tmp_path / "a")
    m, conf = check_layout(res, "tracking", "core")
    from p2us_pin.controllers.registry import lookup

    gains = conf["controllers"][0]["gains"]
    assert gains == {**lookup("PD").GAINS, "kp": 1500.0}  # every default written, the file's value kept
    assert m["units"]["rms"] == "m"
    again = pp.run(str(tmp_path / "a" / "config.toml"), out=tmp_path / "b")
    assert again.metrics["controllers"]["PD"]["rms"] == m["controllers"]["PD"]["rms"]  # to the last digit


def test_gait_layout(tmp_path):
    res = pp.run("kelly5_hs12", out=tmp_path / "g")
    m, _ = check_layout(res, "walker_gait", "walker")
    assert m["units"]["step_length_m"] == "m" and m["units"]["peak_torques_Nm"] == "N m"
    log = res.out / "solver.log"  # IPOPT's banner, printed once per process, is captured when it is printed
    assert not log.exists() or "Ipopt" in log.read_text()
    report = (res.out / "report.md").read_text()
    assert "| step_length_m |" in report and "walker_gait" in report


def test_walk_layout_writes_its_time_series(tmp_path, monkeypatch):
    """The walk's record (t, q, tau, contact forces) becomes timeseries_walk.npz (stand-in walk: the
    layout, not the walk, is under test here)."""
    import p2us_pin.families.walker.walk_run as walk_run

    recs = [(0.005 * i, np.full(9, 0.1 * i), np.full(6, 2.0 * i), {"toe_r": np.array([1.0, 500.0 + i])})
            for i in range(4)]
    monkeypatch.setattr(walk_run, "gait_trajectory", lambda cfg: ([], {}))
    monkeypatch.setattr(walk_run, "walk_from_config",
                        lambda cfg, tr, **kw: ({"steps": 3, "fell": False, "sim_time_s": 0.015}, {"records": recs}))
    monkeypatch.setattr("p2us_pin.families.walker.walk_run.write_walk_outputs",
                        lambda out, cfg, metrics, log, gf=None: (out / "metrics.json").write_text(json.dumps(metrics)))
    cfg = tmp_path / "w.toml"
    cfg.write_text('[scenario]\nkind = "walker_walk"\nname = "w"\n[walk]\nsteps = 3\n')
    res = pp.run(str(cfg), out=tmp_path / "w")
    m, _ = check_layout(res, "walker_walk", "walker")
    z = np.load(res.out / "timeseries_walk.npz")
    assert z["t"].tolist() == [0.0, 0.005, 0.01, 0.015] and z["q"].shape == (4, 9) and z["tau"][3, 0] == 6.0
    assert z["force_toe_r"][2].tolist() == [1.0, 502.0]
    assert m["units"]["sim_time_s"] == "s"
    assert pp.load_results(res.out).metrics["steps"] == 3  # a walk's folder reads back


@pytest.mark.slow
@pytest.mark.parametrize("name, kind, family", [("stewart_sine", "stewart_tracking", "stewart"),
                                                ("wmr_mrafc_line", "wmr_mrafc", "wheeled")])
def test_every_family_layout(tmp_path, name, kind, family):
    cfg = load_config(name)
    cfg.simulation.duration = 0.3
    try:
        res = pp.run(cfg, out=tmp_path / name)
    except pp.SimulationDiverged as e:
        res = e.results
    check_layout(res, kind, family)
