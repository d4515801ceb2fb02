"""P2US: the SI reading of the paper's Table 2 against the two mm readings, and the duration bounds.

    python benchmarks/p2us_units.py --run [--out results/units]   # 6 maneuver runs + 3 Table 4 sweeps
    python benchmarks/p2us_units.py [--out results/units]         # tables only (from the run folders)

Readings (configs): ``si`` = ``p2us_maneuver{1,2}.toml`` / ``p2us_uncertainty.toml`` (the shipped SI
configs, run with ``backend = "compiled"``, plots and scene off); ``mm`` = ``*_mm.toml`` (Table 2
read in mm, the disturbances converted: 2-4 N); ``mm_mN`` = ``*_mm_mN.toml`` (the same gains, the
disturbance numbers in the mm model's force unit: 2-4 mN). The first table needs no run: the
bounds on the paper's unstated duration T from its own Tables 3-5 (p2us_pin.families.p2us.units).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from p2us_pin.families.p2us.paper import LEVELS, PAPER  # noqa: E402
from p2us_pin.families.p2us.units import duration_bounds, paper_duration_rows  # noqa: E402

READINGS = {"si": "", "mm": "_mm", "mm_mN": "_mm_mN"}
CASES = {"m1": "p2us_maneuver1", "m2": "p2us_maneuver2", "t4": "p2us_uncertainty"}
CTRL = ("FL", "SM", "ABS")


def run_all(out: Path) -> None:
    import p2us_pin as pp

    for reading, suffix in READINGS.items():
        for case, base in CASES.items():
            cfg = tomllib.load(open(ROOT / "configs" / f"{base}{suffix}.toml", "rb"))
            cfg["simulation"]["backend"] = "compiled"
            cfg["outputs"].update(plots=False, scene=False)
            cfg["controllers"] = [c for c in cfg["controllers"] if c.get("label", c["name"]) in CTRL]
            t0 = time.time()
            pp.run(cfg, out / f"{reading}_{case}", force=True)
            print(f"{reading}_{case}: {time.time() - t0:.1f} s", flush=True)


def tau_check(out: Path, tau: float = 0.01) -> None:
    """The mm readings of maneuver 1 again with SM's and ABS's tau = ``tau`` m/s (the SI configs' value)."""
    import p2us_pin as pp

    for reading in ("mm", "mm_mN"):
        cfg = tomllib.load(open(ROOT / "configs" / f"p2us_maneuver1{READINGS[reading]}.toml", "rb"))
        cfg["outputs"].update(plots=False, scene=False)
        for c in cfg["controllers"]:
            if "tau" in c["gains"]:
                c["gains"]["tau"] = tau
        res = pp.run(cfg, out / f"{reading}_m1_tau{tau:g}", force=True)
        print(f"{reading}, tau = {tau:g} m/s: RMS [mm] "
              + ", ".join(f"{k} {1e3 * m['rms']:.4g}" for k, m in res.metrics["controllers"].items()))


def _trapz(y, t):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def profile(npz: Path) -> dict:
    """Error figures of one run [m, s]: per axis RMS/STD/MAX, of the norm RMS/STD/MAX/ITAE/IAE/IASE/ITASE."""
    d = np.load(npz)
    t = d["t"] - d["t"][0]
    ex = d["x"][:, :3] - d["x_ref"][:, :3]
    e = np.linalg.norm(ex, axis=1)
    out = {"T": float(t[-1]), "rms": float(np.sqrt(np.mean(e**2))), "std": float(np.std(e)), "max": float(e.max()),
           "itae": _trapz(t * e, t), "iae": _trapz(e, t), "iase": _trapz(e**2, t), "itase": _trapz(t * e**2, t)}
    for i, a in enumerate("xyz"):
        out[f"rms_{a}"] = float(np.sqrt(np.mean(ex[:, i] ** 2)))
        out[f"std_{a}"] = float(np.std(ex[:, i]))
        out[f"max_{a}"] = float(np.abs(ex[:, i]).max())
    out["t_energy"] = out["itase"] / out["iase"]
    out["t_abs"] = out["itae"] / out["iae"]
    return out


def g(x, n=4):
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{n}g}"


def print_paper_bounds() -> None:
    print("## Paper: bounds on the maneuver duration T [s] from its own tables\n")
    print("| table | ctrl | ITASE/IASE (T >=) | ITAE sqrt(2/ITASE) (T >=) | IASE/RMS^2, tables in m (T =) "
          "| same, tables in mm | IASE/STD^2 at 25 % / 35 % (T <=) |")
    print("|---|---|---|---|---|---|---|")
    mm = {(r["table"], r["controller"]): r for r in paper_duration_rows("mm")}
    for r in paper_duration_rows("m"):
        up = (f"{g(r['t_upper_25'])} / {g(r['t_upper_35'])}" if "t_upper_25" in r else "-")
        print(f"| {r['table']} | {r['controller']} | {g(r['t_energy'], 3)} | {g(r['t_cs'], 3)} | {g(r['t_rms'], 3)} "
              f"| {g(mm[(r['table'], r['controller'])]['t_rms'], 2)} | {up} |")
    print()


def load_case(out: Path, reading: str, case: str):
    d = out / f"{reading}_{case}"
    if not (d / "metrics.json").exists():
        return None
    return d


def print_ours(out: Path) -> dict:
    score = {}
    for case, man, tab in (("m1", "maneuver1", "Table 3"), ("m2", "maneuver2", "Table 5")):
        print(f"## {tab} ({man}, 30 %): ours per reading [mm, m s^2, m^2 s, m^2 s^2, s]; paper in brackets\n")
        print("| reading | ctrl | RMS | STD | MAX | ITAE | IASE | ITASE | ITASE/IASE | ITAE/IAE "
              "| T >= (bounds) | T <= IASE/STD^2 |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        pub = PAPER[man]
        axes = []
        for reading in READINGS:
            d = load_case(out, reading, case)
            if d is None:
                continue
            logs = []
            for c in CTRL:
                p = profile(d / f"timeseries_{c}.npz")
                b = duration_bounds(p["itae"], p["iase"], p["itase"], p["rms"], p["std"])
                pr = pub["rms_mm"].get(c)
                for key, ours, paper in (("rms", 1e3 * p["rms"], pr), ("itae", p["itae"], pub["itae"][c]),
                                         ("iase", p["iase"], pub["iase"][c]), ("itase", p["itase"], pub["itase"][c])):
                    if paper:
                        logs.append((c, math.log10(ours / paper)))
                pe = pub["itase"][c] / pub["iase"][c]
                axes.append(f"| {reading} | {c} | " + " | ".join(
                    " / ".join(g(1e3 * p[f"{q}_{a}"], 3) for q in ("rms", "std", "max")) for a in "xyz") + " |")
                print(f"| {reading} | {c} | {g(1e3 * p['rms'])} ({g(pr)}) | {g(1e3 * p['std'])} | {g(1e3 * p['max'])} "
                      f"| {g(p['itae'])} ({g(pub['itae'][c])}) | {g(p['iase'])} ({g(pub['iase'][c])}) "
                      f"| {g(p['itase'])} ({g(pub['itase'][c])}) | {g(p['t_energy'], 3)} ({g(pe, 3)}) "
                      f"| {g(p['t_abs'], 3)} | {g(b['t_lower'], 3)} | {g(b['t_upper'], 4)} |")
            score[(reading, case)] = logs
        print(f"\n{tab}: error components [mm], RMS / STD / MAX per axis\n")
        print("| reading | ctrl | x | y | z |\n|---|---|---|---|---|")
        print("\n".join(axes))
        print()
    print("## Table 4 (maneuver 1, error STD [mm], mean over the plant seeds); paper in brackets\n")
    print("| reading | ctrl | " + " | ".join(f"{round(100 * lv)} %" for lv in LEVELS) + " | 5 -> 35 % |")
    print("|---|---|" + "---|" * (len(LEVELS) + 1))
    for reading in READINGS:
        d = load_case(out, reading, "t4")
        if d is None:
            continue
        sw = json.loads((d / "metrics.json").read_text())["sweep"]
        levels = [float(x) for x in sw["levels"]]
        logs = []
        for c in CTRL:
            std = sw["controllers"][c]["std"]
            cells = []
            for i, lv in enumerate(LEVELS):
                j = min(range(len(levels)), key=lambda k: abs(levels[k] - lv))
                paper = PAPER["uncertainty_std"][c][i]
                logs.append((c, math.log10(std[j] / paper)))
                cells.append(f"{g(1e3 * std[j])} ({g(1e3 * paper)})")
            print(f"| {reading} | {c} | " + " | ".join(cells) + f" | {100 * (std[-1] / std[0] - 1):+.0f} % |")
        score[(reading, "t4")] = logs
    print()
    print("## Distance to the paper: mean |log10(ours / paper)| over the published cells "
          "(factor = 10^mean)\n")
    def cell(v):
        if not v:
            return "-"
        m = float(np.mean(np.abs(v)))
        return f"{m:.2f} (x{10**m:.3g}, n={len(v)})"

    print("| reading | Table 3 + RMS | Table 5 + RMS | Table 4 | FL | SM | ABS | all |")
    print("|---|---|---|---|---|---|---|---|")
    for reading in READINGS:
        per_case = [[x for _, x in score.get((reading, case), [])] for case in ("m1", "m2", "t4")]
        allc = [cx for case in ("m1", "m2", "t4") for cx in score.get((reading, case), [])]
        per_ctrl = [[x for c2, x in allc if c2 == c] for c in CTRL]
        print(f"| {reading} | " + " | ".join(cell(v) for v in per_case + per_ctrl)
              + f" | {cell([x for _, x in allc])} |")
    print("\nITASE/IASE [s] (error-energy-weighted mean time; paper: Table 3 / Table 5):\n")
    print("| reading | " + " | ".join(f"{c} m1 | {c} m2" for c in CTRL) + " |")
    print("|---|" + "---|" * (2 * len(CTRL)))
    pe = {(man, c): PAPER[man]["itase"][c] / PAPER[man]["iase"][c] for man in ("maneuver1", "maneuver2") for c in CTRL}
    print("| paper | " + " | ".join(f"{pe[('maneuver1', c)]:.2f} | {pe[('maneuver2', c)]:.2f}" for c in CTRL) + " |")
    for reading in READINGS:
        vals = []
        for c in CTRL:
            for case in ("m1", "m2"):
                d = load_case(out, reading, case)
                vals.append(g(profile(d / f"timeseries_{c}.npz")["t_energy"], 3) if d else "-")
        print(f"| {reading} | " + " | ".join(vals) + " |")
    return score


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--run", action="store_true", help="run the 9 scenarios first (about 12 min on 2 cores)")
    ap.add_argument("--tau-check", action="store_true",
                    help="rerun the mm readings of maneuver 1 with tau = 0.01 m/s (about 30 s)")
    ap.add_argument("--out", default=str(ROOT / "results" / "units"))
    a = ap.parse_args(argv)
    out = Path(a.out)
    if a.run:
        run_all(out)
    if a.tau_check:
        tau_check(out)
    print_paper_bounds()
    print_ours(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
