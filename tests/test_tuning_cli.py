"""`p2us-pin tune`: Harmony Search of one controller's gains on eq. 52, seeded and reproducible."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from p2us_pin.core.tuning import default_bounds, tune_scenario
from p2us_pin.core.config import bundled_config_path


def test_tune_is_seeded_and_improves_on_the_start(tmp_path):
    cfg = bundled_config_path("p2us_maneuver1")
    a = tune_scenario(cfg, "FL", horizon=0.25, seed=5, hms=4, iterations=4)
    b = tune_scenario(cfg, "FL", horizon=0.25, seed=5, hms=4, iterations=4)
    assert a["gains"] == b["gains"] and a["seed"] == 5
    assert a["evaluations"] == 8
    assert a["objective"] <= a["objective_start"]  # the config's gains are the first harmony
    for k, (lo, hi) in a["bounds"].items():
        assert lo <= a["gains"][k] <= hi


def test_default_bounds_are_a_decade_around_the_gains():
    b = default_bounds({"kp": 100.0, "kd": 5.0, "tau": 0.01})
    assert b == {"kp": (10.0, 1000.0), "kd": (0.5, 50.0)}


@pytest.mark.parametrize("args, msg", [(["--controller", "XX"], "no controller labelled 'XX'"),
                                       (["--bound", "foo=1:2"], "has no gain 'foo'"),
                                       (["--bound", "zeta=3"], "GAIN=LO:HI")])
def test_tune_cli_bad_input_exits_2(args, msg):
    r = subprocess.run([sys.executable, "-m", "p2us_pin.cli", "tune", "p2us_maneuver1", *args],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert msg in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_tune_cli_writes_json(tmp_path):
    r = subprocess.run([sys.executable, "-m", "p2us_pin.cli", "tune", "p2us_maneuver1", "--controller", "FL",
                        "--horizon", "0.2", "--hms", "3", "--iterations", "2", "--seed", "1", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    out = json.loads((tmp_path / "tuning.json").read_text())
    assert out["label"] == "FL" and out["seed"] == 1 and set(out["gains"]) >= {"kp", "kd"}
