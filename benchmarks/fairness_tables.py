"""Markdown tables of the P2US fairness study from its sweep folder (docs/p2us.md, "Fairness study").

    p2us-pin sweep configs/p2us_fairness.toml --executor dask --out results/sweep-p2us_fairness
    python benchmarks/fairness_tables.py results/sweep-p2us_fairness

Prints: the tuned gains next to Table 2 (and each tuning's objective before / after), the
per-case table (mean ± std over the case's runs; n = 1 for the fixed cases) and Table 4 (error STD
at 5 % and 35 % over the plant seeds, and its change).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

LABELS = ["FL", "SM", "ABS"]


def ms(x, scale=1.0, digits=4):
    x = np.asarray(x, float) * scale
    if len(x) == 1:
        return f"{x[0]:.{digits}g}"
    return f"{x.mean():.{digits}g} ± {x.std(ddof=1):.2g}"


def main(folder: str) -> None:
    out = Path(folder)
    t = pd.read_parquet(out / "runs.parquet") if (out / "runs.parquet").exists() else pd.read_csv(out / "runs.csv")
    tuning = [json.loads(p.read_text()) for p in sorted((out / "tuning").glob("*.json"))]
    print("### Tuned gains (equal Harmony Search)\n")
    print("| controller | tuned gains | evaluations | penalised | objective Table 2 -> tuned | wall [s] |")
    print("|---|---|---|---|---|---|")
    timing = {p.stem: json.loads(p.read_text()) for p in (out / "timing").glob("tune-*.json")}
    for r in sorted(tuning, key=lambda r: LABELS.index(r["label"]) if r["label"] in LABELS else 9):
        g = ", ".join(f"{k} {v:.4g}" for k, v in r["gains"].items() if k in r["bounds"])
        print(f"| {r['label']} | {g} | {r['evaluations']} | {r['penalised']} | "
              f"{r['objective_start']:.4g} -> {r['objective']:.4g} | {timing.get(r['key'], {}).get('wall_s', float('nan')):.0f} |")
    print("\n### Out of sample (maneuver 1 unless named; first 4 s; mm; mean ± std over the case's runs)\n")
    print("| case | n | " + " | ".join(f"{lab} RMS [mm]" for lab in LABELS) + " | " +
          " | ".join(f"{lab} mean abs dF/dt [N/s]" for lab in LABELS) + " | failures |")
    print("|---|---|" + "---|" * (2 * len(LABELS) + 1))
    for case, g in t.groupby("case", sort=False):
        cells = []
        for lab in LABELS:
            cells.append(ms(g[g.label == lab]["m.rms"], 1e3))
        for lab in LABELS:
            cells.append(ms(g[g.label == lab]["m.mean_dforce"], 1.0, 3))
        n = int((g.label == LABELS[0]).sum())
        print(f"| {case} | {n} | " + " | ".join(cells) + f" | {int(g['failure'].notna().sum())} |")
    print("\n### Table 4 (error STD [mm] over the plant seeds, phases 0, first 4 s)\n")
    print("| level | " + " | ".join(LABELS) + " |")
    print("|---|" + "---|" * len(LABELS))
    means = {}
    for case, lv in (("t4_05", "5 %"), ("m1_30_draws", "30 % (+ random phases)"), ("t4_35", "35 %")):
        g = t[t.case == case]
        if not len(g):
            continue
        print(f"| {lv} | " + " | ".join(ms(g[g.label == lab]["m.std"], 1e3) for lab in LABELS) + " |")
        means[case] = {lab: g[g.label == lab]["m.std"].mean() for lab in LABELS}
    if "t4_05" in means and "t4_35" in means:
        print("| 5 -> 35 % | " + " | ".join(f"{100 * (means['t4_35'][lab] / means['t4_05'][lab] - 1):+.1f} %"
                                          for lab in LABELS) + " |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "results/sweep-p2us_fairness")
