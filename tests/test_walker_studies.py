"""The bundled walker studies end to end (slow): the full push study (8 phases x 2 directions, bisection to
0.5 N s), the degradation table, the walk on mu = 0.3 and the second, faster gait."""
import json

import pytest

from p2us_pin.cli import main

from conftest import ROOT

pytestmark = pytest.mark.slow


def _run(name, tmp_path):
    assert main(["run", str(ROOT / "configs" / f"{name}.toml"), "--out", str(tmp_path / name), "--quiet"]) == 0
    return json.loads((tmp_path / name / "metrics.json").read_text())


def test_full_push_study(tmp_path):
    m = _run("walker_push_study", tmp_path)
    rows = m["study"]["rows"]
    assert len(rows) == 16 and {r["direction"] for r in rows} == {"forward", "backward"}
    assert sorted({r["phase"] for r in rows}) == [k / 8 for k in range(8)]
    for r in rows:
        assert r["resolution_Ns"] == 0.5
        if not r["lower_bound"]:
            assert 0 < r["first_failed_Ns"] - r["max_recovered_Ns"] <= 0.5
    assert any(r["max_recovered_Ns"] > 5 for r in rows)
    assert (tmp_path / "walker_push_study" / "push_study.png").is_file()


def test_degradation_table(tmp_path):
    m = _run("walker_degradation", tmp_path)
    rows = {r["label"]: r for r in m["study"]["rows"]}
    ref, worst = rows["as configured (reference)"], rows["all of the above (plant seed 0)"]
    assert ref["success"] and ref["max_slip_per_step_m"] < 1e-3
    assert worst["max_slip_per_step_m"] > 2 * ref["max_slip_per_step_m"]
    assert worst["force_mismatch_median_N"] > 2 * ref["force_mismatch_median_N"]
    assert not rows["plant masses and inertias +-15 % (seed 0)"]["success"]   # it slips: the check can fail


def test_walk_on_the_sheets_friction(tmp_path):
    m = _run("walker_walk_mu03", tmp_path)
    assert m["plant_mu"] == 0.3 and m["steps"] >= 20 and not m["fell"]
    assert m["success"], m["checks_failed"]
    assert m["max_slip_per_step_m"] <= 1e-3
    g = json.loads((tmp_path / "walker_walk_mu03" / "gait" / "gait.json").read_text())
    assert g["friction_use_max"] <= 0.8 + 1e-6      # the plan stays 20 % inside the cone of mu = 0.3


def test_second_gait_faster_walk(tmp_path):
    m = _run("walker_walk_fast", tmp_path)
    g = json.loads((tmp_path / "walker_walk_fast" / "gait" / "gait.json").read_text())
    assert g["success"] and abs(g["speed_mps"] - 1.7) < 1e-6
    assert m["steps"] >= 20 and not m["fell"] and m["failure"] is None
    assert abs(m["mean_step_length_m"] / m["planned_step_length_m"] - 1) < 0.03
    assert all(L > 0 for L in m["step_lengths_m"])
