"""Benchmarks of the walker work package (issue 5).

    PYTHONPATH=. python benchmarks/bench_walker.py [--out DIR] [--repeat 3] [--skip-walk]

* Kelly five-link: objective, IPOPT iterations, IPOPT wall time (best of --repeat solves; build time of
  the NLP reported apart) and max local error for configs/kelly5_{trap25,trap100,hs12,hs25,hs50}.toml.
* walker.urdf gait (configs/walker_gait.toml): objective, step length / time, speed, peak torques, friction
  cone margin, wall time.
* closed loop (configs/walker_walk.toml): steps, fell, slip, cone violations, step lengths, QP tick time,
  real-time factor, push recovery.
Writes bench_walker.json (and the per-run outputs) under --out (default results/bench_walker, git-ignored).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from p2us_pin.families.walker import optimize_gait, run_walk  # noqa: E402

KELLY = ["kelly5_trap25", "kelly5_trap100", "kelly5_hs12", "kelly5_hs25", "kelly5_hs50"]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "bench_walker")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-walk", action="store_true")
    a = ap.parse_args(argv)
    out = a.out
    out.mkdir(parents=True, exist_ok=True)
    res = {"kelly5": [], "machine_note": "2-core CPU machine shared with other jobs; times are wall clock"}
    print(f"{'config':16s} {'method':14s} {'N':>4s} {'objective':>12s} {'iter':>5s} {'ipopt_s':>8s} "
          f"{'build_s':>8s} {'max_local_err':>13s}")
    for name in KELLY:
        runs = [optimize_gait(ROOT / "configs" / f"{name}.toml", out / name if i == 0 else None)
                for i in range(a.repeat)]
        best = min(runs, key=lambda r: r["wall_s"])
        row = {"config": name, "method": best["method"], "N": best["segments"], "objective": best["objective"],
               "iterations": best["iterations"], "wall_s_best": best["wall_s"],
               "wall_s_all": [r["wall_s"] for r in runs], "build_s": runs[0]["build_s"],
               "max_local_error": best["max_local_error"], "status": best["status"]}
        res["kelly5"].append(row)
        print(f"{name:16s} {row['method']:14s} {row['N']:4d} {row['objective']:12.4f} {row['iterations']:5d} "
              f"{row['wall_s_best']:8.3f} {row['build_s']:8.3f} {row['max_local_error']:13.3e}")
    # Hermite-Simpson compressed (no config of its own): same problem as kelly5_hs25
    from p2us_pin.families.walker.kelly5 import Kelly5Problem
    t0 = time.perf_counter()
    pc = Kelly5Problem("hs_compressed", 25)
    build = time.perf_counter() - t0
    rc = min((pc.solve() for _ in range(a.repeat)), key=lambda r: r["wall_s"])
    pc.analyse(rc)
    row = {"config": "(hs_compressed)", "method": "hs_compressed", "N": 25, "objective": rc["objective"],
           "iterations": rc["iterations"], "wall_s_best": rc["wall_s"], "build_s": build,
           "max_local_error": rc["max_local_error"], "status": rc["status"]}
    res["kelly5"].append(row)
    print(f"{'(hs_compressed)':16s} {row['method']:14s} {25:4d} {row['objective']:12.4f} {row['iterations']:5d} "
          f"{row['wall_s_best']:8.3f} {row['build_s']:8.3f} {row['max_local_error']:13.3e}")
    t = time.perf_counter()
    g = optimize_gait(ROOT / "configs" / "walker_gait.toml", out / "walker_gait")
    g["end_to_end_s"] = time.perf_counter() - t
    res["walker_gait"] = g
    print("walker gait:", json.dumps({k: g[k] for k in ("objective", "iterations", "wall_s", "build_s",
                                                          "status", "step_length_m", "step_time_s", "speed_mps",
                                                          "peak_torques_Nm", "friction_cone_margin_N",
                                                          "max_local_error", "domain_durations_s")}))
    if not a.skip_walk:
        w = dict(run_walk(ROOT / "configs" / "walker_walk.toml", out / "walker_walk", force=True).metrics)
        # real-time factor is sensitive to other jobs on this shared 2-core machine: best of --repeat walks
        from p2us_pin.families.walker.models import walker_robot
        from p2us_pin.families.walker.trajectory_io import load_trajectory
        from p2us_pin.families.walker.walk import WalkSettings, simulate_walk
        tr = load_trajectory(out / "walker_gait" / "trajectory.npz")
        rts = [simulate_walk(tr, walker_robot(), walker_robot(), WalkSettings())["real_time_factor"]
               for _ in range(a.repeat)]
        # peer in the same run: the controller without the swing-heel task and with a contact switch
        # (the controller before issue 12), to show what the task and the detection cost per tick
        peer = WalkSettings(w_swing=0.0, contact_sensing="force")
        w["real_time_factor_joint_space_peer_runs"] = [
            simulate_walk(tr, walker_robot(), walker_robot(), peer)["real_time_factor"] for _ in range(a.repeat)]
        w["real_time_factor_runs"] = rts
        w["real_time_factor_best"] = max(rts)
        res["walker_walk"] = w
        print("walk:", json.dumps({k: w.get(k) for k in ("steps", "fell", "max_slip_per_step_m",
                                                           "friction_cone_violations", "mean_step_length_m",
                                                           "planned_step_length_m", "qp_tick_us_median",
                                                           "qp_solve_us_median", "controller_tick_us_median",
                                                           "plant_step_us_median", "real_time_factor", "real_time_factor_runs",
                                                           "real_time_factor_joint_space_peer_runs", "push")}))
    (out / "bench_walker.json").write_text(json.dumps(res, indent=2))
    return res


if __name__ == "__main__":
    main()
