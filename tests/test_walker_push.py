"""Push recovery and the walk studies: the bisection, a two-phase smoke study through `p2us-pin run`
(the full 8-phase study is slow), a variants study, and the studies' config errors."""
import json

import numpy as np
import pytest

from p2us_pin.cli import main
from p2us_pin.families.walker.trajectory_io import save_trajectory

HEAD = '[scenario]\nkind = "walker_walk"\nname = "s"\n[walk]\ntrajectory = "{traj}"\nsteps = 3\n[outputs]\nscene = false\n'


@pytest.fixture(scope="module")
def traj(walker_plan, tmp_path_factory):
    p = tmp_path_factory.mktemp("push") / "trajectory.npz"
    save_trajectory(p, walker_plan[1], np.zeros(1), "walker")
    return p


def test_push_smoke_study_through_the_pipeline(traj, tmp_path, capsys):
    cfg = tmp_path / "ps.toml"
    cfg.write_text(HEAD.format(traj=traj.as_posix()) + '[study]\nkind = "push"\nphases = [0.5, 0.75]\n'
                   'max_impulse_Ns = 48.0\nresolution_Ns = 24.0\n')
    assert main(["run", str(cfg), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    rows = m["study"]["rows"]
    assert m["study"]["kind"] == "push" and len(rows) == 4            # 2 phases x 2 directions
    assert {(r["phase"], r["direction"]) for r in rows} == {(0.5, "forward"), (0.5, "backward"), (0.75, "forward"),
                                                           (0.75, "backward")}
    for r in rows:   # a bracket: recovered below, failed above, 2 walks (48, then 24)
        assert r["walks"] == 2 and not r["lower_bound"] and r["max_recovered_Ns"] < r["first_failed_Ns"] <= 48.0
    # the success criterion passes and fails: 48 N s is never recovered; 24 N s backward is (30-35 N s in
    # the full study), forward it is not (15-22 N s)
    by = {(r["phase"], r["direction"]): r["max_recovered_Ns"] for r in rows}
    assert by[(0.5, "backward")] == by[(0.75, "backward")] == 24.0 and by[(0.75, "forward")] == 0.0
    assert len(m["runs"]) == 5 and all(v["failure"] is None for v in m["runs"].values())
    table = (tmp_path / "o" / "table.md").read_text()
    assert "forward push recovered" in table and "| 0.750 |" in table
    assert (tmp_path / "o" / "push_study.png").is_file()


def test_variants_study_and_its_config_errors(traj, tmp_path, capsys):
    cfg = tmp_path / "v.toml"
    base = HEAD.format(traj=traj.as_posix()) + '[study]\nkind = "variants"\n'
    cfg.write_text(base + '[[study.variants]]\nlabel = "heavy plant"\nset = { "plant.uncertainty" = 0.3 }\n')
    assert main(["run", str(cfg), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    rows = m["study"]["rows"]
    assert [r["label"] for r in rows] == ["as configured (reference)", "heavy plant"]
    assert rows[1]["plant_mu"] == 0.6 and rows[0]["steps"] >= 3
    assert "| heavy plant |" in (tmp_path / "o" / "table.md").read_text()
    capsys.readouterr()
    for bad, msg in (('set = { "plant.uncertanty" = 0.3 }', "study.variants[0].set: plant.uncertanty: unknown key; "
                                                            "did you mean 'uncertainty'?"),
                     ('set = { "plant.uncertainty" = 2.0 }', "study.variants[0].set: plant.uncertainty = 2.0"),
                     ('set = { "walk.gait_config" = "x.toml" }', "not the gait")):
        cfg.write_text(base + f'[[study.variants]]\nlabel = "x"\n{bad}\n')
        assert main(["run", str(cfg), "--out", str(tmp_path / "never")]) == 2
        err = capsys.readouterr().err
        assert msg in err and len(err.strip().splitlines()) == 1, err
    cfg.write_text(HEAD.format(traj=traj.as_posix()) + '[study]\nkind = "push"\nphases = [1.5]\n')
    assert main(["run", str(cfg), "--out", str(tmp_path / "never")]) == 2
    assert "study.phases" in capsys.readouterr().err
    assert not (tmp_path / "never").exists()
