"""Markdown tables of the limit-cycle sweep (docs/p2us.md, "Realistic sensing and limit-cycle onsets").

    p2us-pin sweep configs/p2us_limit_cycles.toml --out results/sweep-p2us_limit_cycles
    python benchmarks/limit_cycle_tables.py results/sweep-p2us_limit_cycles

Prints, per controller label: the onset table (the shortest control period and the largest
force-rate limit at which the run limit-cycles, i.e. the detector's ``lc_detected`` = 1, or
diverges), then every run: RMS error, commanded and delivered force rate, the detector's amplitude
and frequency. Cases are named ``base_1ms``, ``dt_<N>ms`` (control period N ms, no slew limit) and
``rate_<R>`` (1 kHz, force-rate limit R N/s), as in configs/p2us_limit_cycles.toml.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd


def period_ms(case: str) -> float | None:
    if case == "base_1ms":
        return 1.0
    if case.startswith("dt_") and case.endswith("ms"):
        return float(case[3:-2])
    return None


def rate_limit(case: str) -> float | None:
    if case == "base_1ms":
        return float("inf")
    if case.startswith("rate_"):
        return float(case[5:])
    return None


def cycles(row) -> bool:
    return bool(row["m.lc_detected"] == 1.0) or isinstance(row["failure"], str) and bool(row["failure"])


def fmt(x, digits=3):
    return "-" if x is None or (isinstance(x, float) and not np.isfinite(x)) else f"{x:.{digits}g}"


def main(folder: str) -> None:
    out = Path(folder)
    t = pd.read_parquet(out / "runs.parquet") if (out / "runs.parquet").exists() else pd.read_csv(out / "runs.csv")
    if "failure" not in t.columns:
        t["failure"] = None
    labels = list(dict.fromkeys(t["label"]))
    print("### Onsets (first period / rate limit at which the commanded force limit-cycles or the run diverges)\n")
    print("| controller | no limit cycle up to [ms] | limit-cycles from [ms] | no limit cycle down to [N/s] | "
          "limit-cycles from [N/s] |")
    print("|---|---|---|---|---|")
    for lab in labels:
        g = t[t.label == lab]
        per = sorted(((period_ms(c), cycles(r)) for c, r in zip(g["case"], g.to_dict("records"))
                      if period_ms(c) is not None), key=lambda p: p[0])
        rat = sorted(((rate_limit(c), cycles(r)) for c, r in zip(g["case"], g.to_dict("records"))
                      if rate_limit(c) is not None), key=lambda p: -p[0])
        first_p = next((p for p, c in per if c), None)
        last_ok_p = max((p for p, c in per if not c and (first_p is None or p < first_p)), default=None)
        first_r = next((r for r, c in rat if c), None)
        last_ok_r = min((r for r, c in rat if not c and (first_r is None or r > first_r)), default=None)
        ok_p = fmt(last_ok_p) if last_ok_p is not None else f"none (limit-cycles at {fmt(per[0][0])})"
        lc_p = fmt(first_p) if first_p is not None else f"none (to {fmt(per[-1][0])})"
        ok_r = fmt(last_ok_r) if last_ok_r is not None else "none (limit-cycles without a slew limit)"
        lc_r = (fmt(first_r) if first_r is not None and np.isfinite(first_r) else
                "already without a slew limit" if first_r is not None else f"none (to {fmt(rat[-1][0])})")
        print(f"| {lab} | {ok_p} | {lc_p} | {ok_r} | {lc_r} |")
    print("\n### Every run (first 2 s of maneuver 1; the detector on the last second)\n")
    print("| case | controller | RMS [mm] | mean abs du/dt [N/s] | mean abs dF/dt [N/s] | peak F [N] | "
          "oscillation RMS above 5 Hz [N] | at [Hz] | limit cycle | failure |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for case in dict.fromkeys(t["case"]):
        for r in t[t.case == case].to_dict("records"):
            fail = r["failure"] if isinstance(r["failure"], str) else ""
            print(f"| {case} | {r['label']} | {fmt(r['m.rms'] * 1e3, 4)} | {fmt(r['m.mean_dcommand'])} | "
                  f"{fmt(r['m.mean_dforce'])} | {fmt(r['m.peak_force'])} | {fmt(r['m.lc_amplitude_N'])} | "
                  f"{fmt(r['m.lc_freq_Hz'])} | {'yes' if cycles(r) else 'no'} | {fail[:60]} |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "results/sweep-p2us_limit_cycles")
