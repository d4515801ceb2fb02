"""The ``stewart_tracking`` kind end to end through ``p2us-pin run``: the results folder, and one-line
errors (exit 2) for references outside the workspace, singular poses, infeasible designs, bad keys."""

from __future__ import annotations

import json

import pytest

from p2us_pin.cli import main

BASE = """
[scenario]
name = "stewart_test"
kind = "stewart_tracking"

[reference]
kind = "sinusoid"
{reference}

[[plants]]
name = "heavy"
mass = 1.5
inertia = 1.5

[[controllers]]
name = "PD"
gains = {{ kp = 5e5, kd = 3e4, gravity = 0.0 }}

[[controllers]]
name = "TypeII"
label = "Type II"
gains = {{ kp = 5e5, kv = 3e4, s1 = 16.7, layer = 4.0 }}
{extra}

[simulation]
duration = {duration}
steady_window_s = 0.2

[outputs]
bandwidth = false
{outputs}
"""


def _write(tmp_path, name="s.toml", reference="", extra="", duration=0.5, outputs=""):
    p = tmp_path / name
    p.write_text(BASE.format(reference=reference, extra=extra, duration=duration, outputs=outputs))
    return p


def test_run_writes_the_results_folder(tmp_path):
    p = _write(tmp_path)
    out = tmp_path / "res"
    assert main(["run", str(p), "--out", str(out), "--quiet"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert set(m["controllers"]) == {"PD / ideal", "Type II / ideal", "PD / hydraulic", "Type II / hydraulic"}
    hyd = m["controllers"]["Type II / hydraulic"]
    for k in ("leg", "dof", "leg_rms", "position_rms", "force_peak", "pressure", "valve_saturation_fraction",
              "relief_s", "cavitation_s", "end_stop_s"):
        assert k in hyd, k
    assert len(hyd["leg"]["rms"]) == 6 and len(hyd["dof"]["ss"]) == 6
    assert 0 < hyd["layer_ratio_max"] and 0 <= hyd["outside_layer_fraction"] <= 1  # the robust law's record
    assert m["design"]["Type II"]["rho_at_zero"] > 0 and m["hydraulics"]["modal_hz"][0] > 5
    assert {r["controller"] for r in m["claim"]} == {"PD", "Type II"}
    for f in ("config.toml", "report.md", "scene.html", "leg_error.png", "task_error.png", "forces.png",
              "pressures.png", "valve.png", "timeseries_Type_II_hydraulic.npz", "actuators_Type_II_hydraulic.npz"):
        assert (out / f).is_file(), f
    rep = (out / "report.md").read_text()
    assert "## The paper's claim" in rep and "## Robust designs" in rep and "## Hydraulic figures" in rep
    assert (out / "scene.html").stat().st_size > 100_000  # meshcat's self-contained page with the animation


@pytest.mark.parametrize("reference, extra, message", [
    ('translation_m = [0.05, 0.05, 0.40]\nramp_s = 0.0\nphase_deg = [0, 0, 90, 0, 0, 0]', "", "beyond the usable stroke"),
    ("max_condition = 1.5", "", "near-singular: condition number of the leg Jacobian"),
    ("", '[[controllers]]\nname = "TypeI"\ngains = { kp = 5e5, kv = 0.0 }', "not Hurwitz"),
    ("", '[uncertainty]\nmass_range = [0.3, 1.5]\n[[controllers]]\nname = "TypeI"', "Assumption 2"),
    ("ramp = 1.0", "", "reference.ramp: unknown key; did you mean 'ramp_s'?"),
    ("", '[actuation]\nmodes = ["hydraulics"]', "actuation.modes"),
])
def test_bad_input_is_a_one_line_error(tmp_path, capsys, reference, extra, message):
    p = _write(tmp_path, reference=reference, extra=extra)
    assert main(["run", str(p), "--out", str(tmp_path / "r"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and "Traceback" not in err
    if "stroke" in message:
        assert "leg 'leg" in err and "m beyond" in err
