"""Re-tune ABS by the paper's own method: Harmony Search on eq. 52 (Obj = ITAE + w mean|dF/dt|).

Set-up (maneuver 1 of the physical ``p2us`` model, configs/p2us_maneuver1.toml): the paper's
slider disturbances, 30 % plant uncertainty (factor seed 7), the HSA-planned reference, and the
first ``--horizon`` seconds of the 10 s maneuver. Tuned: zeta, lam, eps, b, gamma, all in log10
inside the bounds below; tau fixed at the config's 0.01 m/s. Gains violating b (eps + lam) - 0.25 > 0
are rejected by the controller and cost the tuner's PENALTY (infeasible). The paper's Table 2
gains are the first harmony of the initial memory; the rest is drawn uniformly (seeded).

    PYTHONPATH=. python benchmarks/tune_abs.py [--seed 11] [--horizon 3.0] [--hms 15] [--iterations 105]

Prints one JSON object: settings, wall time, number of evaluations, how many were penalised
(``infeasible_stability``: rejected by the stability condition; the rest of ``penalised``: diverged
runs), objective (and Table 2's on the same horizon), ITAE, mean|dF/dt| and the tuned gains.
"""

from __future__ import annotations

import argparse
import json
import time
import tomllib
from pathlib import Path

from p2us_pin.study import build_scenario
from p2us_pin.tuning import PENALTY, tune_gains

ROOT = Path(__file__).resolve().parents[1]
#: generous search box, gain units as in controllers/abs.py (zeta kg^2/s^2, lam/eps/b 1/s, gamma m/s)
BOUNDS = {"zeta": (0.01, 2000.0), "lam": (0.5, 100.0), "eps": (0.5, 100.0), "b": (0.1, 100.0),
          "gamma": (0.1, 20.0)}
TABLE2 = {"zeta": 0.0512, "lam": 3.2843, "eps": 2.9827, "b": 1.9789, "gamma": 1.1258}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "p2us_maneuver1.toml"))
    ap.add_argument("--seed", type=int, default=11, help="HSA seed")
    ap.add_argument("--horizon", type=float, default=3.0, help="s of the maneuver simulated per evaluation")
    ap.add_argument("--hms", type=int, default=15, help="harmony memory size")
    ap.add_argument("--iterations", type=int, default=105, help="improvisations (evaluations = hms + iterations)")
    ap.add_argument("--du-weight", type=float, default=1e-4, help="weight of mean|dF/dt| in eq. 52 [s^2 m/N]")
    a = ap.parse_args(argv)
    with open(a.config, "rb") as f:
        cfg = tomllib.load(f)
    abs_cfg = [c for c in cfg["controllers"] if c.get("label", c["name"]) == "ABS"][0]
    tau = float(abs_cfg["gains"]["tau"])
    t0 = time.perf_counter()
    sc = build_scenario(cfg, duration=a.horizon)
    # bandwidth in decades (every gain is log-scale): 0.3 decade -> 0.03 decade, geometric decay
    hsa = {"hms": a.hms, "iterations": a.iterations, "hmcr": 0.9, "par": 0.3, "bandwidth": 0.3,
           "bandwidth_min": 0.03}
    r = tune_gains("ABS", sc.nominal, sc.plant, sc.reference, sc.disturbance, BOUNDS, fixed={"tau": tau},
                   sim={**sc.sim, "duration": a.horizon}, hsa=hsa, seed=a.seed, du_weight=a.du_weight,
                   log_scale=tuple(BOUNDS), init=[TABLE2])
    paper_obj = r.evaluated[0][1]  # the first harmony is Table 2's
    out = {"config": Path(a.config).name, "model": cfg["robot"]["urdf"], "uncertainty": cfg["robot"]["uncertainty"],
           "uncertainty_seed": cfg["robot"]["uncertainty_seed"], "horizon_s": a.horizon, "hsa_seed": a.seed,
           "hsa": hsa, "bounds": BOUNDS, "log_scale": list(r.log_scale), "du_weight": a.du_weight,
           "evaluations": r.evaluations, "wall_s": round(time.perf_counter() - t0, 1),
           "objective": r.objective, "itae": r.itae, "mean_dforce": r.mean_dforce,
           "objective_table2": paper_obj,
           "penalised": sum(1 for _, v in r.evaluated if v >= PENALTY),
           "infeasible_stability": sum(1 for g, _ in r.evaluated if g["b"] * (g["eps"] + g["lam"]) - 0.25 <= 0),
           "gains": {k: float(f"{v:.6g}") for k, v in r.gains.items()}}
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
